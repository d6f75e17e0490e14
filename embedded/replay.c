/*
 * Replays a recording (replay_samples.h, written at test time by
 * tests/test_embedded.py from sepahrs.tools.simulate) through the runtime for
 * every scheme and attitude form, from the default parameters, and prints each
 * sample's status and quaternion as the hex bits of sepahrs_real:
 *   "<combination> <sample> <status> <q_w> <q_x> <q_y> <q_z>"   (combination: the index in COMBINATIONS)
 * The same source runs on the host (stdout) and on the Cortex-M4 under QEMU
 * (-DSEPAHRS_SEMIHOSTING: output by semihosting), so the outputs compare exactly.
 *
 * -DREPLAY_ONLY=k     run only combination k of COMBINATIONS
 * -DREPLAY_LIMIT=n    only the first n samples
 * -DREPLAY_QUIET      no getter call and no output: only sepahrs_update runs (instruction counting in QEMU)
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "sepahrs.h"
#include "replay_samples.h"

#ifdef SEPAHRS_SEMIHOSTING
#include "semihosting.h"
#define EMIT(line) semihosting_write(line)
#else
#include <stdio.h>
#define EMIT(line) fputs(line, stdout)
#endif

#ifndef REPLAY_LIMIT
#define REPLAY_LIMIT REPLAY_COUNT
#endif
#ifdef REPLAY_QUIET
#define REPLAY_QUIET_FLAG 1
#else
#define REPLAY_QUIET_FLAG 0
#endif

/* Every filter of the model, in its order (generated/python/model.py FILTER_KERNELS). */
static const sepahrs_filter_kind COMBINATIONS[SEPAHRS_FILTER_COUNT] = SEPAHRS_FILTER_KINDS;

/* Appends the hex digits of the bits of x (8 for float, 16 for double) and a separator. */
static char *put_hex(char *out, uint64_t bits, int digits, char separator)
{
    static const char DIGITS[] = "0123456789abcdef";
    int i;
    for (i = digits - 1; i >= 0; --i) {
        *out++ = DIGITS[(bits >> (4 * i)) & 15u];
    }
    *out++ = separator;
    return out;
}

static uint64_t real_bits(sepahrs_real x)
{
    uint64_t bits = 0;
    memcpy(&bits, &x, sizeof x); /* little-endian on both hosts: the low bytes */
    return bits;
}

static void emit_sample(size_t combination, size_t k, sepahrs_status status, const sepahrs_real q[4])
{
    char line[128], *out = line;
    int i;
    out = put_hex(out, combination, 1, ' ');
    out = put_hex(out, k, 8, ' ');
    out = put_hex(out, status, 8, ' ');
    for (i = 0; i < 4; ++i) {
        out = put_hex(out, real_bits(q[i]), 2 * (int)sizeof(sepahrs_real), i == 3 ? '\n' : ' ');
    }
    *out = '\0';
    EMIT(line);
}

static void replayed(size_t combination)
{
    sepahrs_params params;
    sepahrs_state state;
    sepahrs_real q[4];
    size_t k;
    sepahrs_default_params(&params);
    params.scheme = COMBINATIONS[combination].scheme;
    params.attitude = COMBINATIONS[combination].attitude;
    if (sepahrs_init(&state, &params) != SEPAHRS_OK) {
        EMIT("init failed\n");
        return;
    }
    for (k = 0; k < REPLAY_LIMIT; ++k) {
        sepahrs_status status = sepahrs_update(&state, REPLAY_GYR[k], REPLAY_ACC[k], REPLAY_MAG[k], REPLAY_DT[k]);
        if (!REPLAY_QUIET_FLAG) {
            sepahrs_get_quaternion(&state, q);
            emit_sample(combination, k, status, q);
        }
    }
}

int main(void)
{
#ifdef REPLAY_ONLY
    replayed(REPLAY_ONLY);
#else
    size_t c;
    for (c = 0; c < SEPAHRS_FILTER_COUNT; ++c) {
        replayed(c);
    }
#endif
    EMIT("done\n");
    return 0;
}
