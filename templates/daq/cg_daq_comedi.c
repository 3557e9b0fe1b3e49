/*
 * cg_daq_comedi.c - the comedi backend of codegen's real-time loop: a DAQ card through libcomedi
 * (Debian package libcomedi-dev; link with -lcomedi).
 *
 * The design's [daq.comedi] table names the subdevices and channels: the counter of an encoder
 * sensor (read with comedi_data_read, its value the free-running counter the controller unwraps)
 * or the analog input of an ADC sensor (its raw code), the analog output of the DAC actuator
 * (written with comedi_data_write, the DAC code as the controller computes it), and optionally
 * a logged analog input (an accelerometer; volts through the channel's range). Every subdevice,
 * channel and range is checked against the card before the loop starts: a missing device or
 * channel is one line and exit status 2. The counter must already count the encoder (a
 * board-specific INSN_CONFIG at setup, e.g. quadrature mode): this backend only reads it.
 *
 * The reference comes from --reference FILE (float64 little-endian, one per period of wall time,
 * missed periods included; the last one holds after its end) or holds 0.
 */
#define _GNU_SOURCE
#include "cg_daq.h"

#include <comedilib.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CG_DAQ_MAX_REFERENCE 100000000u /* reference samples at most (800 MB) */

typedef struct {
    comedi_t *dev;
    const cg_daq_design_t *design;
    const cg_daq_options_t *opt;
    double *reference;
    uint64_t n_reference;
    double hold;
    comedi_range *ai_range;
    lsampl_t ai_maxdata;
} comedi_ctx_t;

static comedi_ctx_t g_comedi;

static const char *subdevice_kind(int type)
{
    switch (type) {
    case COMEDI_SUBD_AI: return "analog input";
    case COMEDI_SUBD_AO: return "analog output";
    case COMEDI_SUBD_DI: return "digital input";
    case COMEDI_SUBD_DO: return "digital output";
    case COMEDI_SUBD_DIO: return "digital I/O";
    case COMEDI_SUBD_COUNTER: return "counter";
    case COMEDI_SUBD_TIMER: return "timer";
    case COMEDI_SUBD_UNUSED: return "unused";
    default: return "another kind";
    }
}

/* Subdevice, channel and range of a [daq.comedi] field against the card; 0 or -1 with err. */
static int check_channel(comedi_t *dev, const char *device, const char *field, const int32_t *sc, int type,
                         char *err, size_t n)
{
    int nsub = comedi_get_n_subdevices(dev);
    if (sc[0] < 0 || sc[0] >= nsub) {
        snprintf(err, n, "daq.comedi.%s.subdevice: got %d, expected a subdevice of %s (it has %d)", field, (int)sc[0],
                 device, nsub);
        return -1;
    }
    int t = comedi_get_subdevice_type(dev, (unsigned)sc[0]);
    if (t != type) {
        snprintf(err, n, "daq.comedi.%s.subdevice: got %d, expected a%s %s subdevice of %s (it is %s)", field,
                 (int)sc[0], type == COMEDI_SUBD_AI || type == COMEDI_SUBD_AO ? "n" : "", subdevice_kind(type), device,
                 subdevice_kind(t));
        return -1;
    }
    int nch = comedi_get_n_channels(dev, (unsigned)sc[0]);
    if (sc[1] < 0 || sc[1] >= nch) {
        snprintf(err, n, "daq.comedi.%s.channel: got %d, expected a channel of subdevice %d of %s (it has %d)", field,
                 (int)sc[1], (int)sc[0], device, nch);
        return -1;
    }
    if (type != COMEDI_SUBD_COUNTER) {
        int nr = comedi_get_n_ranges(dev, (unsigned)sc[0], (unsigned)sc[1]);
        if (sc[2] < 0 || sc[2] >= nr) {
            snprintf(err, n, "daq.comedi.%s.range: got %d, expected a range of channel %d of subdevice %d of %s "
                             "(it has %d)", field, (int)sc[2], (int)sc[1], (int)sc[0], device, nr);
            return -1;
        }
    }
    return 0;
}

static int load_reference(comedi_ctx_t *c, const char *path, char *err, size_t n)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, n, "--reference: got %s, expected a readable file (%s)", path, strerror(errno));
        return -1;
    }
    long size = (fseek(f, 0, SEEK_END) == 0) ? ftell(f) : -1L;
    if (size <= 0 || size % 8 != 0 || (unsigned long)size / 8u > CG_DAQ_MAX_REFERENCE || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        snprintf(err, n, "--reference: got %s (%ld bytes), expected 1..%u float64 values (8 bytes each)", path, size,
                 CG_DAQ_MAX_REFERENCE);
        return -1;
    }
    c->n_reference = (uint64_t)size / 8u;
    c->reference = malloc((size_t)size);
    if (c->reference == NULL || fread(c->reference, 8, (size_t)c->n_reference, f) != (size_t)c->n_reference) {
        fclose(f);
        snprintf(err, n, "--reference: cannot read %s", path);
        return -1;
    }
    fclose(f);
    for (uint64_t i = 0; i < c->n_reference; i++) {
        double v = c->reference[i];
        if (!(v == v) || v > 1e300 || v < -1e300) {
            snprintf(err, n, "--reference: got a value that is not finite at sample %llu of %s, expected finite "
                             "values", (unsigned long long)i, path);
            return -1;
        }
    }
    return 0;
}

static int write_code(comedi_ctx_t *c, uint32_t code, char *err, size_t n);
static int open_checked(comedi_ctx_t *c, const cg_daq_design_t *d, const cg_daq_options_t *o, char *err, size_t n);

/* Open and check the card; on a failure release what was taken (nothing is written to the card). */
static int comedi_open_backend(cg_daq_driver_t *drv, const cg_daq_design_t *d, const cg_daq_options_t *o, char *err,
                               size_t n)
{
    comedi_ctx_t *c = &g_comedi;
    drv->ctx = c;
    if (open_checked(c, d, o, err, n) != 0) {
        if (c->dev != NULL) {
            comedi_close(c->dev);
            c->dev = NULL;
        }
        free(c->reference);
        c->reference = NULL;
        drv->ctx = NULL;
        return -1;
    }
    /* the amplifier's input at zero before anything else runs */
    return write_code(c, d->zero_code, err, n);
}

static int open_checked(comedi_ctx_t *c, const cg_daq_design_t *d, const cg_daq_options_t *o, char *err, size_t n)
{
    memset(c, 0, sizeof *c);
    c->design = d;
    c->opt = o;
    if (o->reference_path != NULL && load_reference(c, o->reference_path, err, n) != 0) {
        return -1;
    }
    c->dev = comedi_open(o->device);
    if (c->dev == NULL) {
        /* the field the device came from: the design's, or the command line's */
        snprintf(err, n, "%s: got %s, expected a comedi device (%s)",
                 o->device == d->comedi_device ? "daq.comedi.device" : "--device", o->device,
                 comedi_strerror(comedi_errno()));
        return -1;
    }
    int sensor_type = d->sensor_is_adc ? COMEDI_SUBD_AI : COMEDI_SUBD_COUNTER;
    const char *sensor_field = d->sensor_is_adc ? "analog_in" : "counter";
    if (check_channel(c->dev, o->device, sensor_field, d->comedi_sensor, sensor_type, err, n) != 0 ||
        check_channel(c->dev, o->device, "analog_out", d->comedi_analog_out, COMEDI_SUBD_AO, err, n) != 0) {
        return -1;
    }
    if (!d->sensor_is_adc) {
        /* the controller unwraps a counter of counter_bits: the card's must wrap at a multiple of 2^bits */
        uint64_t modulus = (uint64_t)comedi_get_maxdata(c->dev, (unsigned)d->comedi_sensor[0],
                                                        (unsigned)d->comedi_sensor[1]) + 1u;
        uint64_t need = 1ull << d->counter_bits;
        if (modulus % need != 0u) {
            snprintf(err, n, "daq.comedi.counter: got a counter of %llu values, expected a multiple of 2^%u "
                             "(sensor.counter_bits)", (unsigned long long)modulus, (unsigned)d->counter_bits);
            return -1;
        }
    }
    lsampl_t ao_max = comedi_get_maxdata(c->dev, (unsigned)d->comedi_analog_out[0], (unsigned)d->comedi_analog_out[1]);
    if (ao_max < d->max_code) {
        snprintf(err, n, "daq.comedi.analog_out: got an output of largest code %u, expected at least the actuator's "
                         "largest code %u (actuator.bits)", (unsigned)ao_max, (unsigned)d->max_code);
        return -1;
    }
    if (!d->sensor_is_adc && d->comedi_analog_in[0] >= 0) {
        if (check_channel(c->dev, o->device, "analog_in", d->comedi_analog_in, COMEDI_SUBD_AI, err, n) != 0) {
            return -1;
        }
        c->ai_range = comedi_get_range(c->dev, (unsigned)d->comedi_analog_in[0], (unsigned)d->comedi_analog_in[1],
                                       (unsigned)d->comedi_analog_in[2]);
        c->ai_maxdata = comedi_get_maxdata(c->dev, (unsigned)d->comedi_analog_in[0], (unsigned)d->comedi_analog_in[1]);
    }
    return 0;
}

static int read_sensor(comedi_ctx_t *c, cg_daq_input_t *in, char *err, size_t n)
{
    const cg_daq_design_t *d = c->design;
    lsampl_t v = 0;
    if (comedi_data_read(c->dev, (unsigned)d->comedi_sensor[0], (unsigned)d->comedi_sensor[1],
                         (unsigned)d->comedi_sensor[2], AREF_GROUND, &v) < 0) {
        snprintf(err, n, "daq.comedi.%s: comedi_data_read failed (%s)", d->sensor_is_adc ? "analog_in" : "counter",
                 comedi_strerror(comedi_errno()));
        return -1;
    }
    in->raw = (uint32_t)v;
    in->analog_in = 0.0;
    if (c->ai_range != NULL) {
        lsampl_t a = 0;
        if (comedi_data_read(c->dev, (unsigned)d->comedi_analog_in[0], (unsigned)d->comedi_analog_in[1],
                             (unsigned)d->comedi_analog_in[2], AREF_GROUND, &a) < 0) {
            snprintf(err, n, "daq.comedi.analog_in: comedi_data_read failed (%s)", comedi_strerror(comedi_errno()));
            return -1;
        }
        in->analog_in = comedi_to_phys(a, c->ai_range, c->ai_maxdata);
    }
    return 0;
}

static int comedi_initial(cg_daq_driver_t *drv, cg_daq_input_t *in, char *err, size_t n)
{
    comedi_ctx_t *c = drv->ctx;
    if (read_sensor(c, in, err, n) != 0) {
        return -1;
    }
    /* at rest the reference is where the plant is: the reset declares the reading to be it */
    c->hold = c->n_reference ? c->reference[0] : 0.0;
    in->reference = c->hold;
    in->control = c->opt->shaper ? CG_DAQ_CTL_SHAPER : 0u;
    return 0;
}

static int comedi_read(cg_daq_driver_t *drv, cg_daq_input_t *in, char *err, size_t n)
{
    comedi_ctx_t *c = drv->ctx;
    if (read_sensor(c, in, err, n) != 0) {
        return -1;
    }
    if (c->n_reference != 0u) {
        c->hold = c->reference[in->period < c->n_reference ? in->period : c->n_reference - 1u];
    }
    in->reference = c->hold;
    in->control = c->opt->shaper ? CG_DAQ_CTL_SHAPER : 0u;
    return 0;
}

static int write_code(comedi_ctx_t *c, uint32_t code, char *err, size_t n)
{
    const cg_daq_design_t *d = c->design;
    if (comedi_data_write(c->dev, (unsigned)d->comedi_analog_out[0], (unsigned)d->comedi_analog_out[1],
                          (unsigned)d->comedi_analog_out[2], AREF_GROUND, (lsampl_t)code) < 0) {
        snprintf(err, n, "daq.comedi.analog_out: comedi_data_write failed (%s)", comedi_strerror(comedi_errno()));
        return -1;
    }
    return 0;
}

static int comedi_write(cg_daq_driver_t *drv, const cg_daq_output_t *out, char *err, size_t n)
{
    return write_code(drv->ctx, out->code, err, n);
}

static void comedi_close_backend(cg_daq_driver_t *drv)
{
    comedi_ctx_t *c = drv->ctx;
    if (c == NULL) {
        return;
    }
    if (c->dev != NULL) {
        char err[256];
        if (write_code(c, c->design->zero_code, err, sizeof err) != 0) {
            fprintf(stderr, "daq: the actuator's zero code was not written: %s\n", err);
        }
        comedi_close(c->dev);
        c->dev = NULL;
    }
    free(c->reference);
    c->reference = NULL;
}

cg_daq_driver_t cg_daq_backend = {"comedi", comedi_open_backend, comedi_initial, comedi_read, comedi_write,
                                  comedi_close_backend, NULL};
