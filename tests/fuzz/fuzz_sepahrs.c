/*
 * libFuzzer harness of the C runtime: arbitrary bytes -> parameters and a
 * sequence of samples -> sepahrs_init / sepahrs_update / sepahrs_update_batch,
 * with the properties of sepahrs_checks.h checked after every call.
 *
 * Build (either precision; -DSEPAHRS_FLOAT with generated/c/sepahrs_filter_float.c):
 *   clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
 *     -Iruntime/c -Igenerated/c -Itests/fuzz tests/fuzz/fuzz_sepahrs.c runtime/c/sepahrs.c \
 *     generated/c/sepahrs_filter_double.c -lm -o fuzz_sepahrs_double
 * Without -fsanitize=fuzzer, tests/fuzz/replay_main.c supplies main() and runs
 * the harness on files (a corpus, a crash); bench/fuzz_long.sh and .ci/embedded.sh build both.
 *
 * Input layout (every read past the end yields zero bytes, so any input is valid):
 *   byte  scheme: (byte mod 5) - 1, so -1..3 (invalid values included)
 *   byte  attitude, the same way
 *   byte  use_raw_gains (bit 0), estimate_field (bit 1), mag_rejection (bit 2)
 *   u32   override mask: bit i set -> real parameter i (the order of `fields` in decoded_params) drawn by
 *         next_real; the next two bits: gain_acc, gain_mag drawn, each the first of 9 values (the layout
 *         of the former 3x3 gains, kept so that the corpus and the crash inputs decode as before); the
 *         bit after them: correction_period drawn (one next_real, scale 0.05 s)
 *   then samples until the input ends, each:
 *     byte  mode: bit 0 mag NULL, bit 1 batch, bits 2-4 batch length - 1
 *     per sample: gyr[3], acc[3], mag[3], dt, each drawn by next_real
 * next_real: a selector byte, top two bits:
 *   0: a special value (0, +-1, +-inf, NaN, the smallest denormal, 3e38, 1e-30, 9.81, ...)
 *   1: int8 * scale / 32            2: int16 * scale / 1024
 *   3: raw bytes as sepahrs_real (4 in float, 8 in double): NaN payloads, inf, denormals, huge values
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "sepahrs_checks.h"

#define MAX_BATCH 8

/* The smallest positive denormal of sepahrs_real. */
#ifdef SEPAHRS_FLOAT
#define SMALLEST_DENORMAL 0x1p-149f
#else
#define SMALLEST_DENORMAL 0x1p-1074
#endif

/* -DSEPAHRS_FUZZ_TRACE: print every decoded call (hex floats) on stderr, to turn a crash into a regression test. */
#ifdef SEPAHRS_FUZZ_TRACE
#define TRACE(...) fprintf(stderr, __VA_ARGS__)
#else
#define TRACE(...) ((void)0)
#endif
#define TRACE_VECTOR(name, v, n)                                                  \
    do {                                                                          \
        int trace_i;                                                              \
        TRACE("%s", name);                                                        \
        for (trace_i = 0; trace_i < (n); ++trace_i) {                             \
            TRACE(" %a", (double)(v)[trace_i]);                                   \
        }                                                                         \
        TRACE("\n");                                                              \
    } while (0)

typedef struct {
    const uint8_t *data;
    size_t size;
    size_t pos;
} reader;

static uint8_t next_byte(reader *r)
{
    return r->pos < r->size ? r->data[r->pos++] : 0;
}

static void next_bytes(reader *r, void *out, size_t n)
{
    uint8_t *bytes = out;
    size_t i;
    for (i = 0; i < n; ++i) {
        bytes[i] = next_byte(r);
    }
}

static sepahrs_real special_value(unsigned index)
{
    static const sepahrs_real SPECIAL[16] = {
        0, 1, -1, (sepahrs_real)9.81, (sepahrs_real)0.01, (sepahrs_real)-0.01, INFINITY, -INFINITY, NAN,
        (sepahrs_real)3.0e38, SMALLEST_DENORMAL, 50, -47, 19, (sepahrs_real)0.5, (sepahrs_real)1e-30,
    };
    return SPECIAL[index & 15u];
}

/* One value: a special one, a small integer multiple of scale / 32 or / 1024, or raw bytes. */
static sepahrs_real next_real(reader *r, double scale)
{
    uint8_t selector = next_byte(r);
    int8_t small;
    int16_t medium;
    sepahrs_real raw;
    switch (selector >> 6) {
    case 0:
        return special_value(selector);
    case 1:
        small = (int8_t)next_byte(r);
        return (sepahrs_real)(small * scale / 32.0);
    case 2:
        next_bytes(r, &medium, sizeof medium);
        return (sepahrs_real)(medium * scale / 1024.0);
    default:
        next_bytes(r, &raw, sizeof raw);
        return raw;
    }
}

static int next_enum(reader *r)
{
    return (int)(next_byte(r) % 5u) - 1;
}

/* The real-valued parameters in the order of the override mask, with their names (for the trace). */
#define REAL_PARAM_COUNT 23
static const char *const REAL_PARAM_NAMES[REAL_PARAM_COUNT] = {
    "tau_acc", "tau_acc_stage", "acc_rejection", "tau_mag", "bias_sigma_motion", "bias_clip", "tau_rest", "rest_gyr_th",
    "rest_acc_th", "rest_min_time", "bias_sigma_rest", "mag_norm_th", "mag_dip_th", "tau_field_reference",
    "new_field_time", "max_rejection_time", "long_rejection_weight", "field_horizontal", "field_up", "gravity",
    "mag_min_horizontal", "gyr_saturation", "dt_max",
};

static void real_params(sepahrs_params *p, sepahrs_real *fields[REAL_PARAM_COUNT])
{
    sepahrs_real *all[REAL_PARAM_COUNT] = {
        &p->tau_acc, &p->tau_acc_stage, &p->acc_rejection, &p->tau_mag, &p->bias_sigma_motion, &p->bias_clip,
        &p->tau_rest, &p->rest_gyr_th, &p->rest_acc_th, &p->rest_min_time, &p->bias_sigma_rest, &p->mag_norm_th,
        &p->mag_dip_th, &p->tau_field_reference, &p->new_field_time, &p->max_rejection_time,
        &p->long_rejection_weight, &p->field_horizontal, &p->field_up, &p->gravity, &p->mag_min_horizontal,
        &p->gyr_saturation, &p->dt_max,
    };
    memcpy(fields, all, sizeof all);
}

/* The parameters: defaults, with the fields selected by the override mask drawn from the input. */
static void decoded_params(reader *r, sepahrs_params *p)
{
    sepahrs_real *fields[REAL_PARAM_COUNT];
    const size_t field_count = REAL_PARAM_COUNT;
    uint8_t flags;
    uint32_t mask;
    size_t i;
    sepahrs_default_params(p);
    real_params(p, fields);
    p->scheme = (sepahrs_scheme)next_enum(r);
    p->attitude = (sepahrs_attitude)next_enum(r);
    flags = next_byte(r);
    p->use_raw_gains = flags & 1u;
    p->estimate_field = (flags >> 1) & 1u;
    p->mag_rejection = (flags >> 2) & 1u;
    next_bytes(r, &mask, sizeof mask);
    for (i = 0; i < field_count; ++i) {
        if (mask & (1u << i)) {
            *fields[i] = next_real(r, 16.0);
        }
    }
    p->gain_acc = (sepahrs_real)0.02;
    p->gain_mag = (sepahrs_real)0.01;
    for (i = 0; i < 9; ++i) {
        if (mask & (1u << field_count)) {
            sepahrs_real drawn = next_real(r, 1.0);
            p->gain_acc = i == 0 ? drawn : p->gain_acc;
        }
        if (mask & (1u << (field_count + 1))) {
            sepahrs_real drawn = next_real(r, 1.0);
            p->gain_mag = i == 0 ? drawn : p->gain_mag;
        }
    }
    if (mask & (1u << (field_count + 2))) {
        p->correction_period = next_real(r, 0.05);
    }
}

/* gyr, acc, mag and dt of one sample. */
static void decoded_sample(reader *r, sepahrs_real gyr[3], sepahrs_real acc[3], sepahrs_real mag[3], sepahrs_real *dt)
{
    int i;
    for (i = 0; i < 3; ++i) {
        gyr[i] = next_real(r, 4.0);
    }
    for (i = 0; i < 3; ++i) {
        acc[i] = next_real(r, 12.0);
    }
    for (i = 0; i < 3; ++i) {
        mag[i] = next_real(r, 60.0);
    }
    *dt = next_real(r, 0.05);
}

static void trace_params(sepahrs_params *p)
{
    sepahrs_real *fields[REAL_PARAM_COUNT];
    size_t i;
    real_params(p, fields);
    TRACE("params scheme %d attitude %d use_raw_gains %d estimate_field %d mag_rejection %d\n", (int)p->scheme,
          (int)p->attitude, p->use_raw_gains, p->estimate_field, p->mag_rejection);
    for (i = 0; i < REAL_PARAM_COUNT; ++i) {
        TRACE("  %s %a\n", REAL_PARAM_NAMES[i], (double)*fields[i]);
    }
    TRACE_VECTOR("  gain_acc:", &p->gain_acc, 1);
    TRACE_VECTOR("  gain_mag:", &p->gain_mag, 1);
    TRACE_VECTOR("  correction_period:", &p->correction_period, 1);
    (void)fields, (void)i, (void)REAL_PARAM_NAMES;
}

static void trace_sample(const char *what, const sepahrs_real *gyr, const sepahrs_real *acc, const sepahrs_real *mag,
                         sepahrs_real dt)
{
    TRACE("%s\n", what);
    TRACE_VECTOR("  gyr", gyr, 3);
    TRACE_VECTOR("  acc", acc, 3);
    if (mag != NULL) {
        TRACE_VECTOR("  mag", mag, 3);
    } else {
        TRACE("  mag NULL\n");
    }
    TRACE_VECTOR("  dt", &dt, 1);
    (void)what, (void)gyr, (void)acc, (void)mag, (void)dt;
}

static void trace_result(sepahrs_status status, const sepahrs_state *state)
{
    sepahrs_real q[4], C[9];
    sepahrs_get_quaternion(state, q);
    sepahrs_get_dcm(state, C);
    TRACE("  -> status 0x%x", (unsigned)status);
    TRACE_VECTOR(" q", q, 4);
    TRACE_VECTOR("     dcm", C, 9);
    (void)status, (void)q, (void)C;
}

static void batch_checked(checked_estimator *e, reader *r, size_t n, int mag_null)
{
    sepahrs_real gyr[3 * MAX_BATCH], acc[3 * MAX_BATCH], mag[3 * MAX_BATCH], dt[MAX_BATCH], q[4 * MAX_BATCH];
    sepahrs_real q_6d[4 * MAX_BATCH], *out_6d = keeps_6d(e) ? q_6d : NULL;
    sepahrs_status statuses[MAX_BATCH], returned;
    size_t k;
    for (k = 0; k < n; ++k) {
        decoded_sample(r, gyr + 3 * k, acc + 3 * k, mag + 3 * k, dt + k);
        trace_sample("batch row", gyr + 3 * k, acc + 3 * k, mag_null ? NULL : mag + 3 * k, dt[k]);
    }
    returned = sepahrs_update_batch(&e->state, n, gyr, acc, mag_null ? NULL : mag, dt, q, out_6d, NULL, statuses);
    trace_result(returned, &e->state);
    check_batch(e, n, returned, q, out_6d, statuses);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    reader r = {data, size, 0};
    sepahrs_params params;
    checked_estimator e;
    sepahrs_status status;
    sepahrs_real gyr[3], acc[3], mag[3], dt;
    decoded_params(&r, &params);
    trace_params(&params);
    checked_init(&e, &params);
    TRACE("init -> 0x%x\n", (unsigned)e.init_status);
    while (r.pos < r.size) {
        uint8_t mode = next_byte(&r);
        int mag_null = mode & 1u;
        if (mode & 2u) {
            batch_checked(&e, &r, 1u + ((mode >> 2) & 7u), mag_null);
            continue;
        }
        decoded_sample(&r, gyr, acc, mag, &dt);
        trace_sample("update", gyr, acc, mag_null ? NULL : mag, dt);
        status = sepahrs_update(&e.state, gyr, acc, mag_null ? NULL : mag, dt);
        trace_result(status, &e.state);
        check_after_call(&e, status, 1);
    }
    return 0;
}
