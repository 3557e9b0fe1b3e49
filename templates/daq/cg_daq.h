/*
 * cg_daq.h - the hand-written runtime of codegen's real-time loop for a Linux target computer.
 *
 * A generated <design>_daq.c binds the design's controller to cg_daq_main(), which runs it every
 * control period on absolute deadlines (clock_nanosleep, TIMER_ABSTIME, CLOCK_MONOTONIC), memory
 * locked (mlockall), SCHED_FIFO at the design's priority when the system permits it (one line on
 * stderr when it does not; the loop then runs under the default scheduler). The I/O goes through
 * a driver (cg_daq_driver_t): one backend per source file, chosen at link time:
 *   cg_daq_sim.c     the nonlinear plant simulator in another process, one sample per period
 *                    through shared memory (codegen daq run --backend sim);
 *   cg_daq_comedi.c  a DAQ card through libcomedi: a counter subdevice for the encoder (or an
 *                    analog input for an ADC sensor), an analog output for the actuator.
 *
 * Deadlines stay on the grid t0 + k T: a period that ends after the next deadline counts a miss
 * for every deadline it passed and the loop waits for the first deadline still ahead (no drift,
 * no burst of late steps). Per period the loop measures the wake-up latency (wake time minus
 * deadline), the compute time (the controller step) and the I/O time (the driver's read and
 * write; on the sim backend that includes waiting for the plant's sample), and records the period's inputs and outputs, so that the run can be replayed
 * through the Python reference (codegen.daq.replay). SIGINT or SIGTERM ends the loop: the driver
 * writes the actuator's zero code and the timing summary is printed on stdout as one JSON line.
 *
 * Build with -ffp-contract=off and never with -ffast-math (the controller's numeric contract).
 */
#ifndef CG_DAQ_H
#define CG_DAQ_H

#include <stddef.h>
#include <stdint.h>

#define CG_DAQ_VERSION 2 /* 2: the record's wake and end times, t0, the sim's stop fields */

/* Bits of the loop's own status word (the controller's CG_STATUS_* bits are separate). */
#define CG_DAQ_STATUS_ENCODER_JUMP 0x01u /* the counter moved farther in one period than the plant can */
#define CG_DAQ_STATUS_LATE         0x02u /* this period ended after the next deadline (the record's) */

/* Control bits that come with a sample. */
#define CG_DAQ_CTL_SHAPER 0x01u /* drive the loop with the shaped reference */
#define CG_DAQ_CTL_STOP   0x02u /* end of the run (sim: the scenario is over); the sample is not used */

/* The inputs of one period. */
typedef struct {
    double reference;  /* the reference (measured units) */
    double analog_in;  /* the logged analog input (V); 0 when the backend has none */
    uint64_t period;   /* set by the loop before read: this period's deadline index k (t0 + k T) */
    uint32_t raw;      /* the sensor reading: counter value or ADC code */
    uint32_t control;  /* CG_DAQ_CTL_* */
} cg_daq_input_t;

/* The outputs of one period. */
typedef struct {
    double command;      /* the controller's command after its limit (plant-input units) */
    uint32_t code;       /* actuator code (DAC code or PWM compare value) */
    uint32_t direction;  /* sign-bit PWM direction; 0 otherwise */
    uint32_t status;     /* the controller's CG_STATUS_* bits */
    uint32_t daq_status; /* CG_DAQ_STATUS_* */
} cg_daq_output_t;

/* What the loop knows of the design (the generated <design>_daq.c fills it). */
typedef struct {
    const char *name;             /* design name */
    const char *target;           /* numeric target */
    uint64_t period_ns;           /* control period (ns) */
    int priority;                 /* default SCHED_FIFO priority (1..99) */
    int cpu;                      /* default CPU to pin to; -1 none */
    uint32_t counter_bits;        /* 16 or 32 for an encoder sensor; 0 for an ADC (no jump check) */
    uint32_t max_counts;          /* largest physically possible counter change per period (counts) */
    uint32_t zero_code;           /* the actuator code of a zero command */
    uint32_t zero_direction;      /* its direction output */
    uint32_t max_code;            /* the largest actuator code */
    const char *comedi_device;    /* [daq.comedi] */
    int32_t comedi_sensor[3];     /* {subdevice, channel, range} of the counter or the ADC input */
    int32_t comedi_analog_in[3];  /* the logged analog input; subdevice -1: none */
    int32_t comedi_analog_out[3]; /* the actuator's analog output */
    int sensor_is_adc;            /* 1: the sensor is an analog input (comedi_sensor is an AI channel) */
} cg_daq_design_t;

/* The design's controller behind two calls (the generated <design>_daq.c wraps its typed functions). */
typedef struct {
    void (*reset)(double reference, uint32_t raw);
    void (*step)(const cg_daq_input_t *in, cg_daq_output_t *out);
} cg_daq_controller_t;

/* The largest CPU --cpu and [daq] cpu accept. */
#define CG_DAQ_MAX_CPU 1023

/* Run options (command line, see usage() in cg_daq.c). */
typedef struct {
    uint64_t periods;          /* control periods of wall time to run (deadlines, missed ones included);
                                  0: until SIGINT/SIGTERM (sim: until the simulator stops) */
    int priority;              /* SCHED_FIFO priority; 0: do not ask for SCHED_FIFO */
    int cpu;                   /* -1: not pinned */
    uint32_t load_ns;          /* extra busy time per period (a test aid: a period the machine cannot hold) */
    int shaper;                /* comedi: drive the loop with the shaped reference (default 1) */
    const char *record_path;   /* binary record of every period; NULL: none */
    uint64_t record_capacity;  /* periods the record holds (the first ones) */
    const char *shm_path;      /* sim: the shared-memory file */
    int fd_in, fd_out;         /* sim: sample-ready and output-ready pipes */
    const char *device;        /* comedi: device file (default the design's) */
    const char *reference_path;/* comedi: float64 little-endian reference per period; NULL: hold the start */
} cg_daq_options_t;

/* The driver interface. Every function returns 0 on success; on failure it writes one line
 * (no newline) into err[n] and returns -1. read blocks until the period's inputs are there
 * (hardware: at once); a read that waits returns 1 when cg_daq_stop_requested() becomes true
 * (a signal), and the loop stops. open writes the actuator's zero code once the channels are
 * checked; close writes it again and releases the device. */
typedef struct cg_daq_driver {
    const char *name;
    int (*open)(struct cg_daq_driver *d, const cg_daq_design_t *design, const cg_daq_options_t *opt,
                char *err, size_t n);
    int (*initial)(struct cg_daq_driver *d, cg_daq_input_t *in, char *err, size_t n);
    int (*read)(struct cg_daq_driver *d, cg_daq_input_t *in, char *err, size_t n);
    int (*write)(struct cg_daq_driver *d, const cg_daq_output_t *out, char *err, size_t n);
    void (*close)(struct cg_daq_driver *d);
    void *ctx;
} cg_daq_driver_t;

/* The backend linked in (cg_daq_sim.c or cg_daq_comedi.c). */
extern cg_daq_driver_t cg_daq_backend;

/* Nonzero once SIGINT or SIGTERM arrived (async-signal-safe to call from a backend's wait). */
int cg_daq_stop_requested(void);

/* One period of the record file, little-endian, 88 bytes (layout printed by --layout). */
typedef struct {
    double reference;     /* input: the reference (measured units) */
    double command;       /* output: the command after its limit (plant-input units) */
    double analog_in;     /* input: the logged analog input (V) */
    int64_t deadline_ns;  /* this period's deadline since the first one, t0 (a multiple of the period) */
    int64_t wake_ns;      /* when the loop woke for it, since t0 (CLOCK_MONOTONIC) */
    int64_t end_ns;       /* when its output was written, since t0 */
    uint32_t raw;         /* input: the sensor reading */
    uint32_t control;     /* input: CG_DAQ_CTL_* */
    uint32_t code;        /* output: actuator code */
    uint32_t direction;   /* output: sign-bit PWM direction */
    uint32_t status;      /* output: the controller's status bits */
    uint32_t daq_status;  /* output: CG_DAQ_STATUS_* */
    uint32_t latency_ns;  /* wake time minus deadline (ns, saturated) */
    uint32_t compute_ns;  /* the controller step with the jump check (ns, saturated) */
    uint32_t io_ns;       /* the driver's read and write (ns, saturated; sim: includes waiting for the plant) */
    uint32_t reserved;
} cg_daq_record_t;

/* The record file: this header, then `periods` records. */
typedef struct {
    char magic[8];           /* "CGDAQREC" */
    uint32_t version;        /* CG_DAQ_VERSION */
    uint32_t record_bytes;   /* sizeof(cg_daq_record_t) */
    uint64_t period_ns;
    uint64_t periods;        /* records that follow */
    int64_t t0_ns;           /* the first deadline, CLOCK_MONOTONIC (ns) */
    double reset_reference;  /* the reset's inputs (the initial reading) */
    uint32_t reset_raw;
    uint32_t reserved;
} cg_daq_record_header_t;

/* The sim backend's shared memory (one file, mapped by both processes). The simulator writes a
 * message (kind, seq and the inputs) and one byte into the sample pipe; the loop reads them,
 * and answers every message with the outputs, ack_seq = seq and one byte into the output pipe.
 * The pipes' system calls order the memory accesses of the two processes. */
typedef struct {
    char magic[8];       /* "CGDAQSHM" */
    uint32_t version;    /* CG_DAQ_VERSION */
    uint32_t kind;       /* CG_DAQ_SIM_RESET, _STEP or _STOP (simulator -> loop) */
    uint64_t seq;        /* message number (simulator -> loop) */
    double reference;    /* simulator -> loop */
    double analog_in;    /* simulator -> loop */
    uint32_t raw;        /* simulator -> loop */
    uint32_t control;    /* simulator -> loop: CG_DAQ_CTL_SHAPER */
    double command;      /* loop -> simulator */
    uint32_t code;       /* loop -> simulator */
    uint32_t direction;  /* loop -> simulator */
    uint32_t status;     /* loop -> simulator */
    uint32_t daq_status; /* loop -> simulator */
    uint64_t ack_seq;    /* loop -> simulator: the message answered */
    uint32_t stop_code;  /* loop -> simulator, at its stop: the actuator's zero code */
    uint32_t stop_direction;
} cg_daq_sim_shm_t;

#define CG_DAQ_SIM_RESET 1u
#define CG_DAQ_SIM_STEP  2u
#define CG_DAQ_SIM_STOP  3u

/* Parse the command line, run the loop, print the summary; returns the process exit status
 * (0 run completed, 1 an I/O or system error during the run, 2 bad options or a device or
 * channel that does not exist, before the loop starts). */
int cg_daq_main(int argc, char **argv, const cg_daq_design_t *design, const cg_daq_controller_t *controller,
                cg_daq_driver_t *driver);

#endif /* CG_DAQ_H */
