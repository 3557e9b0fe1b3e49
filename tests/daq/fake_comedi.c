/*
 * fake_comedi.c - a stand-in for libcomedi in the tests (linked instead of -lcomedi): a card
 * with subdevice 0 an analog input (4 channels, 16 bits, one range -10..10 V), 1 an analog
 * output (2 channels, FAKE_AO_BITS bits, default 16), 2 a counter (1 channel, FAKE_COUNTER_BITS bits,
 * default 32).
 * Only the device file FAKE_DEVICE (default /dev/fake-comedi0) opens.
 * The counter reads FAKE_COUNT (default 0) plus FAKE_JUMP counts from read number FAKE_JUMP_AT
 * on (default never). At comedi_close the number of AO writes and the last code written go
 * to the file FAKE_LOG as "writes=N last=CODE".
 */
#include <comedilib.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct comedi_t_struct {
    int open;
};

static struct comedi_t_struct g_dev;
static int g_errno;
static unsigned long g_reads, g_writes;
static lsampl_t g_last = 0xFFFFFFFFu;
static comedi_range g_range = {-10.0, 10.0, UNIT_volt};

static long env_long(const char *name, long dflt)
{
    const char *v = getenv(name);
    return v ? strtol(v, NULL, 10) : dflt;
}

comedi_t *comedi_open(const char *fn)
{
    const char *dev = getenv("FAKE_DEVICE") ? getenv("FAKE_DEVICE") : "/dev/fake-comedi0";
    if (strcmp(fn, dev) != 0) {
        g_errno = ENOENT;
        return NULL;
    }
    g_dev.open = 1;
    return &g_dev;
}

int comedi_close(comedi_t *it)
{
    const char *log = getenv("FAKE_LOG");
    if (log != NULL) {
        FILE *f = fopen(log, "w");
        if (f != NULL) {
            fprintf(f, "writes=%lu last=%u\n", g_writes, g_last);
            fclose(f);
        }
    }
    it->open = 0;
    return 0;
}

const char *comedi_strerror(int errnum) { return strerror(errnum); }
int comedi_errno(void) { return g_errno; }
int comedi_get_n_subdevices(comedi_t *it) { (void)it; return 3; }

int comedi_get_subdevice_type(comedi_t *it, unsigned int sub)
{
    (void)it;
    static const int types[3] = {COMEDI_SUBD_AI, COMEDI_SUBD_AO, COMEDI_SUBD_COUNTER};
    return sub < 3 ? types[sub] : -1;
}

int comedi_get_n_channels(comedi_t *it, unsigned int sub)
{
    (void)it;
    static const int n[3] = {4, 2, 1};
    return sub < 3 ? n[sub] : -1;
}

lsampl_t comedi_get_maxdata(comedi_t *it, unsigned int sub, unsigned int chan)
{
    (void)it;
    (void)chan;
    if (sub == 1) {
        long bits = env_long("FAKE_AO_BITS", 16);
        return (lsampl_t)((1ul << bits) - 1u);
    }
    if (sub == 2) {
        long bits = env_long("FAKE_COUNTER_BITS", 32);
        return bits >= 32 ? 0xFFFFFFFFu : (lsampl_t)((1ul << bits) - 1u);
    }
    return 65535u;
}

int comedi_get_n_ranges(comedi_t *it, unsigned int sub, unsigned int chan)
{
    (void)it;
    (void)chan;
    return sub < 2 ? 1 : 0;
}

comedi_range *comedi_get_range(comedi_t *it, unsigned int sub, unsigned int chan, unsigned int range)
{
    (void)it;
    (void)sub;
    (void)chan;
    (void)range;
    return &g_range;
}

double comedi_to_phys(lsampl_t data, comedi_range *rng, lsampl_t maxdata)
{
    return rng->min + (rng->max - rng->min) * (double)data / (double)maxdata;
}

int comedi_data_read(comedi_t *it, unsigned int subd, unsigned int chan, unsigned int range, unsigned int aref,
                     lsampl_t *data)
{
    (void)it;
    (void)chan;
    (void)range;
    (void)aref;
    if (subd == 2) {
        unsigned long k = g_reads++;
        long count = env_long("FAKE_COUNT", 0);
        long at = env_long("FAKE_JUMP_AT", -1);
        if (at >= 0 && (long)k >= at) {
            count += env_long("FAKE_JUMP", 0);
        }
        *data = (lsampl_t)count;
    } else {
        *data = 32768u;
    }
    return 1;
}

int comedi_data_write(comedi_t *it, unsigned int subd, unsigned int chan, unsigned int range, unsigned int aref,
                      lsampl_t data)
{
    (void)it;
    (void)chan;
    (void)range;
    (void)aref;
    if (subd != 1) {
        g_errno = EINVAL;
        return -1;
    }
    g_writes++;
    g_last = data;
    return 1;
}
