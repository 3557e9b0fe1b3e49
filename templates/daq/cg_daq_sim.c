/*
 * cg_daq_sim.c - the sim backend of codegen's real-time loop: the nonlinear plant simulator runs
 * in another process (codegen daq run --backend sim) and exchanges one sample per period with the
 * loop through shared memory (cg_daq_sim_shm_t in cg_daq.h), woken by one byte on a pipe each way.
 *
 * The simulator advances its plant by exactly one control period per sample, so the closed loop
 * is the one `codegen simulate` runs, whatever the loop's timing; the loop's own timing (wake-up
 * latency, compute time, deadline misses) is measured as on hardware.
 */
#define _GNU_SOURCE
#include "cg_daq.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#define CG_DAQ_SIM_TIMEOUT_MS 10000 /* the simulator must answer within 10 s */

typedef struct {
    volatile cg_daq_sim_shm_t *shm;
    const cg_daq_design_t *design;
    int fd_in, fd_out;
    uint64_t seq;
} sim_ctx_t;

static sim_ctx_t g_sim;

static int sim_open(cg_daq_driver_t *drv, const cg_daq_design_t *design, const cg_daq_options_t *o, char *err,
                    size_t n)
{
    sim_ctx_t *c = &g_sim;
    drv->ctx = c;
    c->design = design;
    if (o->shm_path == NULL || o->fd_in < 0 || o->fd_out < 0) {
        snprintf(err, n, "sim backend: got no --shm, --fd-in and --fd-out, expected the simulator's (codegen daq run "
                         "--backend sim starts the loop with them)");
        return -1;
    }
    int fd = open(o->shm_path, O_RDWR);
    if (fd < 0) {
        snprintf(err, n, "--shm: got %s, expected the simulator's shared-memory file (%s)", o->shm_path,
                 strerror(errno));
        return -1;
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || (size_t)st.st_size < sizeof(cg_daq_sim_shm_t)) {
        snprintf(err, n, "--shm: got %s, expected a file of at least %zu bytes", o->shm_path,
                 sizeof(cg_daq_sim_shm_t));
        close(fd);
        return -1;
    }
    void *p = mmap(NULL, sizeof(cg_daq_sim_shm_t), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    close(fd);
    if (p == MAP_FAILED) {
        snprintf(err, n, "--shm: cannot map %s (%s)", o->shm_path, strerror(errno));
        return -1;
    }
    c->shm = (volatile cg_daq_sim_shm_t *)p;
    if (memcmp((const void *)c->shm->magic, "CGDAQSHM", 8) != 0 || c->shm->version != CG_DAQ_VERSION) {
        snprintf(err, n, "--shm: got %s, expected a version %d cg_daq shared-memory file", o->shm_path,
                 CG_DAQ_VERSION);
        munmap(p, sizeof(cg_daq_sim_shm_t));
        c->shm = NULL;
        return -1;
    }
    c->fd_in = o->fd_in;
    c->fd_out = o->fd_out;
    c->seq = 0;
    return 0;
}

/* Wait for the simulator's next message (one byte on the sample pipe): 0, 1 when a stop is
 * requested (SIGINT, SIGTERM) while waiting, -1 with err. */
static int sim_wait(sim_ctx_t *c, char *err, size_t n)
{
    struct pollfd p = {c->fd_in, POLLIN, 0};
    const struct timespec timeout = {CG_DAQ_SIM_TIMEOUT_MS / 1000, (CG_DAQ_SIM_TIMEOUT_MS % 1000) * 1000000L};
    sigset_t stop, open_mask;
    sigemptyset(&stop);
    sigaddset(&stop, SIGINT);
    sigaddset(&stop, SIGTERM);
    for (;;) {
        /* the stop signals blocked between the check and the wait, unblocked atomically by ppoll: one that
         * arrives in between interrupts the wait instead of being missed for its whole timeout */
        sigprocmask(SIG_BLOCK, &stop, &open_mask);
        if (cg_daq_stop_requested()) {
            sigprocmask(SIG_SETMASK, &open_mask, NULL);
            return 1;
        }
        int r = ppoll(&p, 1, &timeout, &open_mask);
        int saved = errno;
        sigprocmask(SIG_SETMASK, &open_mask, NULL);
        errno = saved;
        if (r < 0 && errno == EINTR) {
            continue; /* a signal: the head of this loop decides */
        }
        if (r < 0) {
            snprintf(err, n, "sim backend: poll on the sample pipe failed (%s)", strerror(errno));
            return -1;
        }
        if (r == 0) {
            snprintf(err, n, "sim backend: no sample from the simulator in %d ms", CG_DAQ_SIM_TIMEOUT_MS);
            return -1;
        }
        char b;
        ssize_t got = read(c->fd_in, &b, 1);
        if (got == 1) {
            break;
        }
        if (got < 0 && errno == EINTR) {
            continue;
        }
        snprintf(err, n, "sim backend: the simulator closed its pipe");
        return -1;
    }
    __atomic_thread_fence(__ATOMIC_SEQ_CST);
    c->seq++;
    if (c->shm->seq != c->seq) {
        snprintf(err, n, "sim backend: got message %llu, expected %llu", (unsigned long long)c->shm->seq,
                 (unsigned long long)c->seq);
        return -1;
    }
    return 0;
}

static int sim_answer(sim_ctx_t *c, char *err, size_t n)
{
    c->shm->ack_seq = c->seq;
    __atomic_thread_fence(__ATOMIC_SEQ_CST);
    const char b = 'o';
    for (;;) {
        ssize_t w = write(c->fd_out, &b, 1);
        if (w == 1) {
            return 0;
        }
        if (w < 0 && errno == EINTR) {
            continue;
        }
        snprintf(err, n, "sim backend: the simulator closed its output pipe");
        return -1;
    }
}

static void sim_input(sim_ctx_t *c, cg_daq_input_t *in)
{
    in->reference = c->shm->reference;
    in->analog_in = c->shm->analog_in;
    in->raw = c->shm->raw;
    in->control = c->shm->control & CG_DAQ_CTL_SHAPER;
    if (c->shm->kind == CG_DAQ_SIM_STOP) {
        in->control |= CG_DAQ_CTL_STOP;
    }
}

static int sim_initial(cg_daq_driver_t *drv, cg_daq_input_t *in, char *err, size_t n)
{
    sim_ctx_t *c = drv->ctx;
    int w = sim_wait(c, err, n);
    if (w != 0) {
        return w;
    }
    if (c->shm->kind != CG_DAQ_SIM_RESET) {
        snprintf(err, n, "sim backend: got message kind %u first, expected the reset (%u)", c->shm->kind,
                 CG_DAQ_SIM_RESET);
        return -1;
    }
    sim_input(c, in);
    return sim_answer(c, err, n);
}

static int sim_read(cg_daq_driver_t *drv, cg_daq_input_t *in, char *err, size_t n)
{
    sim_ctx_t *c = drv->ctx;
    int w = sim_wait(c, err, n);
    if (w != 0) {
        return w;
    }
    if (c->shm->kind != CG_DAQ_SIM_STEP && c->shm->kind != CG_DAQ_SIM_STOP) {
        snprintf(err, n, "sim backend: got message kind %u, expected a step (%u) or the stop (%u)", c->shm->kind,
                 CG_DAQ_SIM_STEP, CG_DAQ_SIM_STOP);
        return -1;
    }
    sim_input(c, in);
    if ((in->control & CG_DAQ_CTL_STOP) != 0u) {
        return sim_answer(c, err, n);
    }
    return 0;
}

static int sim_write(cg_daq_driver_t *drv, const cg_daq_output_t *out, char *err, size_t n)
{
    sim_ctx_t *c = drv->ctx;
    c->shm->command = out->command;
    c->shm->code = out->code;
    c->shm->direction = out->direction;
    c->shm->status = out->status;
    c->shm->daq_status = out->daq_status;
    return sim_answer(c, err, n);
}

/* The last message: the actuator's zero code in the stop fields (the answer's fields stay as they
 * are, the simulator may still be reading them) and the byte 'z', whatever the simulator waits for. */
static void sim_close(cg_daq_driver_t *drv)
{
    sim_ctx_t *c = drv->ctx;
    if (c != NULL && c->shm != NULL) {
        c->shm->stop_code = c->design->zero_code;
        c->shm->stop_direction = c->design->zero_direction;
        __atomic_thread_fence(__ATOMIC_SEQ_CST);
        const char b = 'z';
        ssize_t w;
        do {
            w = write(c->fd_out, &b, 1);
        } while (w < 0 && errno == EINTR);
        munmap((void *)c->shm, sizeof(cg_daq_sim_shm_t));
        c->shm = NULL;
    }
}

cg_daq_driver_t cg_daq_backend = {"sim", sim_open, sim_initial, sim_read, sim_write, sim_close, NULL};
