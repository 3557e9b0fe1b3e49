/*
 * cg_daq.c - codegen's real-time loop for a Linux target computer (see cg_daq.h).
 *
 * POSIX and Linux calls only (clock_nanosleep, mlockall, sched_setscheduler,
 * sched_setaffinity, sigaction); no heap after the loop starts, no stdio inside it.
 */
#define _GNU_SOURCE
#include "cg_daq.h"

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#if CG_DAQ_VERSION != 2
#error "cg_daq.c and cg_daq.h are from different codegen versions"
#endif

#define CG_DAQ_MAX_PERIODS 100000000ull /* 1e8 periods: a day at 1 kHz */
#define CG_DAQ_MAX_RECORD 10000000ull   /* periods a record holds: 880 MB */
#define CG_DAQ_DEFAULT_RECORD 600000ull /* default capacity: 10 min at 1 kHz (53 MB) */

/* --------------------------------------------------------------- timing histogram
 * Log-linear buckets of nanoseconds: exact below 2048 ns, then 1024 buckets per octave, so a
 * percentile is the lower bound of its bucket, within 0.1 % of the measured value. */
#define CG_HIST_SUB 1024u
#define CG_HIST_BINS (CG_HIST_SUB * 23u)

typedef struct {
    uint64_t bins[CG_HIST_BINS];
    uint64_t n;
    uint32_t min, max;
} cg_hist_t;

static unsigned msb32(uint32_t v) { return 31u - (unsigned)__builtin_clz(v); }

static uint32_t hist_index(uint32_t v)
{
    unsigned s = (v < 2048u) ? 0u : msb32(v) - 10u;
    return CG_HIST_SUB * s + (v >> s);
}

static uint32_t hist_value(uint32_t idx)
{
    if (idx < CG_HIST_SUB) {
        return idx;
    }
    unsigned s = idx / CG_HIST_SUB - 1u;
    return (idx - CG_HIST_SUB * s) << s;
}

static void hist_add(cg_hist_t *h, uint32_t v)
{
    h->bins[hist_index(v)]++;
    if (h->n == 0u || v < h->min) {
        h->min = v;
    }
    if (h->n == 0u || v > h->max) {
        h->max = v;
    }
    h->n++;
}

/* The q-quantile (nearest rank: the smallest value with at least ceil(q n) values at or below it). */
static uint32_t hist_quantile(const cg_hist_t *h, double q)
{
    if (h->n == 0u) {
        return 0u;
    }
    uint64_t rank = (uint64_t)(q * (double)h->n);
    if ((double)rank < q * (double)h->n) {
        rank++;
    }
    if (rank < 1u) {
        rank = 1u;
    }
    uint64_t seen = 0u;
    for (uint32_t i = 0; i < CG_HIST_BINS; i++) {
        seen += h->bins[i];
        if (seen >= rank) {
            uint32_t v = hist_value(i);
            return v < h->min ? h->min : (v > h->max ? h->max : v);
        }
    }
    return h->max;
}

static void print_hist(FILE *f, const char *key, const cg_hist_t *h)
{
    fprintf(f, "\"%s\": {\"min\": %.3f, \"p50\": %.3f, \"p99\": %.3f, \"max\": %.3f}", key,
            (double)(h->n ? h->min : 0u) / 1e3, (double)hist_quantile(h, 0.5) / 1e3,
            (double)hist_quantile(h, 0.99) / 1e3, (double)(h->n ? h->max : 0u) / 1e3);
}

/* ------------------------------------------------------------------- helpers */
static volatile sig_atomic_t g_signal = 0;

static void on_signal(int sig) { g_signal = sig; }

int cg_daq_stop_requested(void) { return g_signal != 0; }

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + (int64_t)ts.tv_nsec;
}

static struct timespec ts_of(int64_t ns)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(ns / 1000000000LL);
    ts.tv_nsec = (long)(ns % 1000000000LL);
    return ts;
}

static uint32_t sat_u32(int64_t v) { return v < 0 ? 0u : (v > (int64_t)UINT32_MAX ? UINT32_MAX : (uint32_t)v); }

/* An unsigned decimal option value in [lo, hi]; 0 on success. */
static int parse_u64(const char *text, uint64_t lo, uint64_t hi, uint64_t *out)
{
    if (text == NULL || *text < '0' || *text > '9') {
        return -1;
    }
    errno = 0;
    char *end = NULL;
    unsigned long long v = strtoull(text, &end, 10);
    if (errno != 0 || end == text || *end != '\0' || v < lo || v > hi) {
        return -1;
    }
    *out = (uint64_t)v;
    return 0;
}

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s [--periods N] [--priority P] [--cpu N] [--record FILE] [--record-periods N]\n"
            "          [--load-ns N] [--no-shaper] [--device PATH] [--reference FILE]\n"
            "          [--shm FILE --fd-in N --fd-out N] [--layout]\n"
            "  --periods N        control periods of wall time to run, missed ones included (default 0: until\n"
            "                     SIGINT or SIGTERM; sim: until the simulator stops)\n"
            "  --priority P       SCHED_FIFO priority 1..99 (default the design's); 0: the default scheduler\n"
            "  --cpu N            pin the loop to CPU N (default the design's; -1: not pinned)\n"
            "  --record FILE      write every period's inputs, outputs and timing (see cg_daq.h)\n"
            "  --record-periods N periods the record holds (default --periods, else 600000)\n"
            "  --load-ns N        busy time added to every period (a test aid)\n"
            "  --no-shaper        comedi: drive the loop with the raw reference\n"
            "  --device PATH      comedi: the device file (default the design's)\n"
            "  --reference FILE   comedi: the reference per period, float64 little-endian (default: hold)\n"
            "  --shm FILE, --fd-in N, --fd-out N   sim: the simulator's shared memory and pipes\n"
            "  --layout           print the record's and the shared memory's layout as JSON and exit\n",
            prog);
}

static void print_layout(void)
{
    printf("{\"version\": %d, \"record\": {\"size\": %zu, \"reference\": %zu, \"command\": %zu, "
           "\"analog_in\": %zu, \"deadline_ns\": %zu, \"wake_ns\": %zu, \"end_ns\": %zu, \"raw\": %zu, \"control\": %zu, \"code\": %zu, "
           "\"direction\": %zu, \"status\": %zu, \"daq_status\": %zu, \"latency_ns\": %zu, \"compute_ns\": %zu, \"io_ns\": %zu}, "
           "\"header\": {\"size\": %zu, \"magic\": %zu, \"version\": %zu, \"record_bytes\": %zu, \"period_ns\": %zu, "
           "\"periods\": %zu, \"t0_ns\": %zu, \"reset_reference\": %zu, \"reset_raw\": %zu}, "
           "\"shm\": {\"size\": %zu, \"magic\": %zu, \"version\": %zu, \"kind\": %zu, \"seq\": %zu, "
           "\"reference\": %zu, \"analog_in\": %zu, \"raw\": %zu, \"control\": %zu, \"command\": %zu, "
           "\"code\": %zu, \"direction\": %zu, \"status\": %zu, \"daq_status\": %zu, \"ack_seq\": %zu, "
           "\"stop_code\": %zu, \"stop_direction\": %zu}}\n",
           CG_DAQ_VERSION, sizeof(cg_daq_record_t), offsetof(cg_daq_record_t, reference),
           offsetof(cg_daq_record_t, command), offsetof(cg_daq_record_t, analog_in),
           offsetof(cg_daq_record_t, deadline_ns), offsetof(cg_daq_record_t, wake_ns),
           offsetof(cg_daq_record_t, end_ns), offsetof(cg_daq_record_t, raw),
           offsetof(cg_daq_record_t, control), offsetof(cg_daq_record_t, code),
           offsetof(cg_daq_record_t, direction), offsetof(cg_daq_record_t, status),
           offsetof(cg_daq_record_t, daq_status), offsetof(cg_daq_record_t, latency_ns),
           offsetof(cg_daq_record_t, compute_ns), offsetof(cg_daq_record_t, io_ns), sizeof(cg_daq_record_header_t),
           offsetof(cg_daq_record_header_t, magic), offsetof(cg_daq_record_header_t, version),
           offsetof(cg_daq_record_header_t, record_bytes), offsetof(cg_daq_record_header_t, period_ns),
           offsetof(cg_daq_record_header_t, periods), offsetof(cg_daq_record_header_t, t0_ns),
           offsetof(cg_daq_record_header_t, reset_reference),
           offsetof(cg_daq_record_header_t, reset_raw), sizeof(cg_daq_sim_shm_t),
           offsetof(cg_daq_sim_shm_t, magic), offsetof(cg_daq_sim_shm_t, version), offsetof(cg_daq_sim_shm_t, kind),
           offsetof(cg_daq_sim_shm_t, seq), offsetof(cg_daq_sim_shm_t, reference),
           offsetof(cg_daq_sim_shm_t, analog_in), offsetof(cg_daq_sim_shm_t, raw),
           offsetof(cg_daq_sim_shm_t, control), offsetof(cg_daq_sim_shm_t, command),
           offsetof(cg_daq_sim_shm_t, code), offsetof(cg_daq_sim_shm_t, direction),
           offsetof(cg_daq_sim_shm_t, status), offsetof(cg_daq_sim_shm_t, daq_status),
           offsetof(cg_daq_sim_shm_t, ack_seq), offsetof(cg_daq_sim_shm_t, stop_code),
           offsetof(cg_daq_sim_shm_t, stop_direction));
}

/* Options from argv; 0, or 2 with one line on stderr (1 for --help/--layout: exit 0 at once). */
static int parse_options(int argc, char **argv, const cg_daq_design_t *d, cg_daq_options_t *o)
{
    memset(o, 0, sizeof *o);
    o->priority = d->priority;
    o->cpu = d->cpu;
    o->shaper = 1;
    o->fd_in = -1;
    o->fd_out = -1;
    o->device = d->comedi_device;
    int capacity_given = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        uint64_t x = 0;
        if (strcmp(a, "--help") == 0) {
            usage(stdout, argv[0]);
            return 1;
        } else if (strcmp(a, "--layout") == 0) {
            print_layout();
            return 1;
        } else if (strcmp(a, "--no-shaper") == 0) {
            o->shaper = 0;
            continue;
        }
        if (v == NULL) {
            fprintf(stderr, "daq: %s: got no value, expected one\n", a);
            return 2;
        }
        i++;
        if (strcmp(a, "--periods") == 0) {
            if (parse_u64(v, 0, CG_DAQ_MAX_PERIODS, &x) != 0) {
                fprintf(stderr, "daq: --periods: got %s, expected an integer 0..%llu\n", v, CG_DAQ_MAX_PERIODS);
                return 2;
            }
            o->periods = x;
        } else if (strcmp(a, "--priority") == 0) {
            if (parse_u64(v, 0, 99, &x) != 0) {
                fprintf(stderr, "daq: --priority: got %s, expected an integer 0..99\n", v);
                return 2;
            }
            o->priority = (int)x;
        } else if (strcmp(a, "--cpu") == 0) {
            if (strcmp(v, "-1") == 0) {
                o->cpu = -1;
            } else if (parse_u64(v, 0, CG_DAQ_MAX_CPU, &x) != 0) {
                fprintf(stderr, "daq: --cpu: got %s, expected -1 or an integer 0..%d\n", v, CG_DAQ_MAX_CPU);
                return 2;
            } else {
                o->cpu = (int)x;
            }
        } else if (strcmp(a, "--load-ns") == 0) {
            if (parse_u64(v, 0, 1000000000ull, &x) != 0) {
                fprintf(stderr, "daq: --load-ns: got %s, expected an integer 0..1000000000\n", v);
                return 2;
            }
            o->load_ns = (uint32_t)x;
        } else if (strcmp(a, "--record") == 0) {
            o->record_path = v;
        } else if (strcmp(a, "--record-periods") == 0) {
            if (parse_u64(v, 1, CG_DAQ_MAX_RECORD, &x) != 0) {
                fprintf(stderr, "daq: --record-periods: got %s, expected an integer 1..%llu\n", v, CG_DAQ_MAX_RECORD);
                return 2;
            }
            o->record_capacity = x;
            capacity_given = 1;
        } else if (strcmp(a, "--shm") == 0) {
            o->shm_path = v;
        } else if (strcmp(a, "--fd-in") == 0 || strcmp(a, "--fd-out") == 0) {
            if (parse_u64(v, 0, INT_MAX, &x) != 0) {
                fprintf(stderr, "daq: %s: got %s, expected a file descriptor number\n", a, v);
                return 2;
            }
            if (a[5] == 'i') {
                o->fd_in = (int)x;
            } else {
                o->fd_out = (int)x;
            }
        } else if (strcmp(a, "--device") == 0) {
            o->device = v;
        } else if (strcmp(a, "--reference") == 0) {
            o->reference_path = v;
        } else {
            fprintf(stderr, "daq: got option %s, expected one of those --help lists\n", a);
            return 2;
        }
    }
    if (!capacity_given) {
        o->record_capacity = o->periods ? (o->periods < CG_DAQ_MAX_RECORD ? o->periods : CG_DAQ_MAX_RECORD)
                                        : CG_DAQ_DEFAULT_RECORD;
    }
    return 0;
}

/* SCHED_FIFO, the CPU and locked memory: each when permitted, one line on stderr when not. */
static void realtime_setup(const cg_daq_options_t *o, int *fifo, int *locked)
{
    *fifo = 0;
    *locked = 0;
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
        *locked = 1;
    } else {
        fprintf(stderr, "daq: memory not locked (mlockall: %s): page faults may delay the loop\n", strerror(errno));
    }
    if (o->cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(o->cpu, &set);
        if (sched_setaffinity(0, sizeof set, &set) != 0) {
            fprintf(stderr, "daq: not pinned to CPU %d (sched_setaffinity: %s)\n", o->cpu, strerror(errno));
        }
    }
    if (o->priority > 0) {
        struct sched_param sp;
        memset(&sp, 0, sizeof sp);
        sp.sched_priority = o->priority;
        if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
            *fifo = 1;
        } else {
            fprintf(stderr, "daq: SCHED_FIFO priority %d not permitted (%s): running under the default "
                            "scheduler, not real-time (run as root or grant CAP_SYS_NICE / an rtprio limit)\n",
                    o->priority, strerror(errno));
        }
    }
}

static int write_record(const char *path, const cg_daq_design_t *d, const cg_daq_record_t *rec, uint64_t n,
                        const cg_daq_input_t *reset_in, int64_t t0)
{
    cg_daq_record_header_t h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, "CGDAQREC", 8);
    h.version = CG_DAQ_VERSION;
    h.record_bytes = (uint32_t)sizeof(cg_daq_record_t);
    h.period_ns = d->period_ns;
    h.periods = n;
    h.t0_ns = t0;
    h.reset_reference = reset_in->reference;
    h.reset_raw = reset_in->raw;
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        fprintf(stderr, "daq: --record: cannot write %s (%s)\n", path, strerror(errno));
        return -1;
    }
    int ok = fwrite(&h, sizeof h, 1, f) == 1 && (n == 0u || fwrite(rec, sizeof *rec, (size_t)n, f) == (size_t)n);
    if (fclose(f) != 0) {
        ok = 0;
    }
    if (!ok) {
        fprintf(stderr, "daq: --record: writing %s failed (%s)\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

int cg_daq_main(int argc, char **argv, const cg_daq_design_t *d, const cg_daq_controller_t *c,
                cg_daq_driver_t *drv)
{
    cg_daq_options_t o;
    int rc = parse_options(argc, argv, d, &o);
    if (rc != 0) {
        return rc == 1 ? 0 : 2;
    }
    static cg_hist_t latency, compute, io; /* static: 190 kB each, locked with the rest */
    cg_daq_record_t *rec = NULL;
    if (o.record_path != NULL) {
        rec = calloc((size_t)o.record_capacity, sizeof *rec);
        if (rec == NULL) {
            fprintf(stderr, "daq: --record-periods: got %" PRIu64 ", expected a record that fits in memory\n",
                    o.record_capacity);
            return 2;
        }
        memset(rec, 0, (size_t)o.record_capacity * sizeof *rec); /* touch every page before mlockall */
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN); /* a simulator gone: write() fails with EPIPE, the loop reports it */
    char err[256] = "";
    if (drv->open(drv, d, &o, err, sizeof err) != 0) {
        fprintf(stderr, "daq: %s\n", err);
        free(rec);
        return 2;
    }
    cg_daq_input_t in0;
    memset(&in0, 0, sizeof in0);
    int ir = drv->initial(drv, &in0, err, sizeof err);
    if (ir < 0) {
        fprintf(stderr, "daq: %s\n", err);
        drv->close(drv);
        free(rec);
        return 2;
    }
    int fifo = 0, locked = 0;
    realtime_setup(&o, &fifo, &locked);

    const int64_t T = (int64_t)d->period_ns;
    uint32_t last_raw = in0.raw;
    uint64_t k = 0, misses = 0, jumps = 0, recorded = 0;
    const char *stopped = "periods";
    int status = 0;
    if (ir > 0) {
        stopped = "signal"; /* before the first sample: nothing runs */
    } else {
        c->reset(in0.reference, in0.raw);
    }
    int64_t t0 = now_ns() + T; /* the first deadline */
    int64_t dl = 0;            /* the next deadline, since t0 */
    while (ir == 0) {
        if (o.periods != 0u && (uint64_t)(dl / T) >= o.periods) {
            break; /* the run's wall time is up (missed deadlines count) */
        }
        if (g_signal != 0) {
            stopped = "signal";
            break;
        }
        struct timespec ts = ts_of(t0 + dl);
        int s = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        if (s == EINTR) {
            continue; /* a signal: the loop's head decides; the deadline stays */
        }
        int64_t wake = now_ns();
        cg_daq_input_t in;
        cg_daq_output_t out;
        memset(&in, 0, sizeof in);
        in.period = (uint64_t)(dl / T);
        int rr = drv->read(drv, &in, err, sizeof err);
        if (rr > 0) {
            stopped = "signal";
            break;
        }
        if (rr < 0) {
            fprintf(stderr, "daq: %s\n", err);
            stopped = "error";
            status = 1;
            break;
        }
        if ((in.control & CG_DAQ_CTL_STOP) != 0u) {
            stopped = "simulator";
            break;
        }
        int64_t t_read = now_ns();
        uint32_t daq_status = 0u;
        if (d->counter_bits != 0u) {
            /* the change as the controller's unwrap sees it: modulo 2^bits, sign-extended */
            int64_t delta = d->counter_bits == 16u ? (int64_t)(int16_t)(uint16_t)(in.raw - last_raw)
                                                   : (int64_t)(int32_t)(in.raw - last_raw);
            if (delta > (int64_t)d->max_counts || -delta > (int64_t)d->max_counts) {
                daq_status |= CG_DAQ_STATUS_ENCODER_JUMP;
                jumps++;
            }
            last_raw = in.raw;
        }
        c->step(&in, &out);
        out.daq_status = daq_status;
        if (o.load_ns != 0u) {
            while (now_ns() - t_read < (int64_t)o.load_ns) {
            }
        }
        int64_t t_step = now_ns();
        if (drv->write(drv, &out, err, sizeof err) != 0) {
            fprintf(stderr, "daq: %s\n", err);
            stopped = "error";
            status = 1;
            break;
        }
        int64_t t_out = now_ns();
        uint32_t lat = sat_u32(wake - (t0 + dl)), comp = sat_u32(t_step - t_read);
        uint32_t io_time = sat_u32((t_read - wake) + (t_out - t_step));
        hist_add(&latency, lat);
        hist_add(&compute, comp);
        hist_add(&io, io_time);
        cg_daq_record_t *r = NULL;
        if (rec != NULL && recorded < o.record_capacity) {
            r = &rec[recorded++];
            r->reference = in.reference;
            r->command = out.command;
            r->analog_in = in.analog_in;
            r->deadline_ns = dl;
            r->wake_ns = wake - t0;
            r->end_ns = t_out - t0;
            r->raw = in.raw;
            r->control = in.control;
            r->code = out.code;
            r->direction = out.direction;
            r->status = out.status;
            r->daq_status = out.daq_status;
            r->latency_ns = lat;
            r->compute_ns = comp;
            r->io_ns = io_time;
        }
        k++;
        dl += T;
        if (t_out - t0 >= dl) {
            /* past the next deadline: every deadline passed is a miss (those of the run: --periods caps
             * them); wait for the first one ahead */
            int64_t passed = (t_out - t0 - dl) / T + 1;
            if (o.periods != 0u && (uint64_t)(dl / T) + (uint64_t)passed > o.periods) {
                passed = (int64_t)o.periods - dl / T;
                passed = passed < 0 ? 0 : passed;
            }
            misses += (uint64_t)passed;
            dl += passed * T;
            if (r != NULL) {
                r->daq_status |= CG_DAQ_STATUS_LATE;
            }
        }
    }
    drv->close(drv); /* the actuator's zero code */
    if (rec != NULL && write_record(o.record_path, d, rec, recorded, &in0, t0) != 0 && status == 0) {
        status = 1;
    }
    free(rec);
    printf("{\"design\": \"%s\", \"target\": \"%s\", \"backend\": \"%s\", \"period_ns\": %" PRIu64
           ", \"periods\": %" PRIu64 ", \"deadline_misses\": %" PRIu64 ", ",
           d->name, d->target, drv->name, d->period_ns, k, misses);
    print_hist(stdout, "latency_us", &latency);
    fputs(", ", stdout);
    print_hist(stdout, "compute_us", &compute);
    fputs(", ", stdout);
    print_hist(stdout, "io_us", &io);
    printf(", \"encoder_jumps\": %" PRIu64 ", \"scheduler\": \"%s\", \"priority\": %d, \"memory_locked\": %s, "
           "\"recorded\": %" PRIu64 ", \"stopped_by\": \"%s\"}\n",
           jumps, fifo ? "SCHED_FIFO" : "SCHED_OTHER", fifo ? o.priority : 0, locked ? "true" : "false", recorded,
           stopped);
    fflush(stdout);
    return status;
}
