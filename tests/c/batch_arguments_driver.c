/*
 * sepahrs_update_batch's array arguments (tests/test_bad_input.py builds and runs it, in either precision):
 *   - gyr, acc or dt NULL with n > 0: SEPAHRS_ERROR_PARAMS returned and as every row's status, the rows'
 *     quaternion and bias the unchanged state's, the state itself unchanged (it was a NULL read);
 *   - out_quaternion_6d in the DCM form (no 6D attitude): refused the same way, its rows the identity;
 *   - out_quaternion_6d in the heading-offset form: each row the 6D quaternion sepahrs_get_quaternion_6d gives
 *     after the same sample through sepahrs_update, bit for bit; with gyr NULL the unchanged state's;
 *   - n = 0 with every array NULL: SEPAHRS_OK, nothing changed;
 *   - after a refused call the same state runs a batch with the arrays as usual.
 * Prints "batch_arguments_driver: ok" and exits 0, or prints the first failure and exits 1.
 */
#include <stdio.h>
#include <string.h>

#include "sepahrs.h"

#define N 4

static const sepahrs_real IDENTITY[4] = {1, 0, 0, 0};

static int failures;

static void expect(int condition, const char *what, const char *case_name)
{
    if (!condition) {
        printf("%s: %s\n", case_name, what);
        ++failures;
    }
}

/* A state of the attitude form, initialised on 20 batches of the samples, with a bias and an attitude of its own;
 * 0 if sepahrs_init fails. */
static int initialised(sepahrs_state *state, sepahrs_attitude attitude, const sepahrs_real *gyr,
                       const sepahrs_real *acc, const sepahrs_real *mag, const sepahrs_real *dt)
{
    sepahrs_params params;
    int k;
    sepahrs_default_params(&params);
    params.attitude = attitude;
    if (sepahrs_init(state, &params) != SEPAHRS_OK) {
        printf("sepahrs_init failed\n");
        return 0;
    }
    for (k = 0; k < 20; ++k) {
        sepahrs_update_batch(state, N, gyr, acc, mag, dt, NULL, NULL, NULL, NULL);
    }
    return 1;
}

/* A refused call's outputs: every row's status SEPAHRS_ERROR_PARAMS, quaternion, 6D quaternion (unless NULL) and
 * bias those of the unchanged state (q_6d_now). */
static void expect_refused_rows(const sepahrs_state *state, const sepahrs_real *q, const sepahrs_real *q_6d,
                                const sepahrs_real q_6d_now[4], const sepahrs_real *bias,
                                const sepahrs_status *statuses, const char *case_name)
{
    sepahrs_real q_now[4], bias_now[3];
    int k;
    sepahrs_get_quaternion(state, q_now);
    sepahrs_get_bias(state, bias_now);
    for (k = 0; k < N; ++k) {
        expect(statuses[k] == SEPAHRS_ERROR_PARAMS, "a row's status not SEPAHRS_ERROR_PARAMS", case_name);
        expect(memcmp(q + 4 * k, q_now, sizeof q_now) == 0, "a row's quaternion not the state's", case_name);
        expect(q_6d == NULL || memcmp(q_6d + 4 * k, q_6d_now, 4 * sizeof *q_6d) == 0,
               "a row's 6D quaternion not the state's", case_name);
        expect(memcmp(bias + 3 * k, bias_now, sizeof bias_now) == 0, "a row's bias not the state's", case_name);
    }
}

int main(void)
{
    static const char *const NAMES[3] = {"gyr NULL", "acc NULL", "dt NULL"};
    sepahrs_real gyr[3 * N], acc[3 * N], mag[3 * N], dt[N], q[4 * N], q_6d[4 * N], bias[3 * N], q_6d_now[4];
    sepahrs_status statuses[N], returned, status;
    sepahrs_state state, before, twin;
    int k, missing;
    for (k = 0; k < N; ++k) {
        gyr[3 * k] = (sepahrs_real)0.01;
        gyr[3 * k + 1] = gyr[3 * k + 2] = 0;
        acc[3 * k] = acc[3 * k + 1] = 0;
        acc[3 * k + 2] = (sepahrs_real)9.81;
        mag[3 * k] = 0;
        mag[3 * k + 1] = 19;
        mag[3 * k + 2] = -47;
        dt[k] = (sepahrs_real)0.01;
    }
    if (!initialised(&state, SEPAHRS_ATTITUDE_DCM, gyr, acc, mag, dt)) {
        return 1;
    }
    for (missing = 0; missing < 3; ++missing) {
        memset(q, 0, sizeof q);
        memset(bias, 0, sizeof bias);
        memset(statuses, 0, sizeof statuses);
        memcpy(&before, &state, sizeof state);
        returned = sepahrs_update_batch(&state, N, missing == 0 ? NULL : gyr, missing == 1 ? NULL : acc, mag,
                                        missing == 2 ? NULL : dt, q, NULL, bias, statuses);
        expect(returned == SEPAHRS_ERROR_PARAMS, "not SEPAHRS_ERROR_PARAMS", NAMES[missing]);
        expect(memcmp(&before, &state, sizeof state) == 0, "the state changed", NAMES[missing]);
        expect_refused_rows(&state, q, NULL, NULL, bias, statuses, NAMES[missing]);
    }

    memset(q_6d, 0, sizeof q_6d);
    memcpy(&before, &state, sizeof state);
    returned = sepahrs_update_batch(&state, N, gyr, acc, mag, dt, q, q_6d, bias, statuses);
    expect(returned == SEPAHRS_ERROR_PARAMS, "not SEPAHRS_ERROR_PARAMS", "out_quaternion_6d in the DCM form");
    expect(memcmp(&before, &state, sizeof state) == 0, "the state changed", "out_quaternion_6d in the DCM form");
    expect_refused_rows(&state, q, q_6d, IDENTITY, bias, statuses, "out_quaternion_6d in the DCM form");

    memcpy(&before, &state, sizeof state);
    expect(sepahrs_update_batch(&state, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL) == SEPAHRS_OK,
           "not SEPAHRS_OK", "n = 0, every array NULL");
    expect(memcmp(&before, &state, sizeof state) == 0, "the state changed", "n = 0, every array NULL");
    returned = sepahrs_update_batch(&state, N, gyr, acc, mag, dt, q, NULL, bias, statuses);
    expect(!(returned & SEPAHRS_ERROR_PARAMS) && memcmp(&before, &state, sizeof state) != 0,
           "the batch after a refused one did not run", "the arrays again");

    if (!initialised(&state, SEPAHRS_ATTITUDE_HEADING_OFFSET, gyr, acc, mag, dt)) {
        return 1;
    }
    memcpy(&twin, &state, sizeof state);
    returned = sepahrs_update_batch(&state, N, gyr, acc, mag, dt, q, q_6d, bias, statuses);
    expect(!(returned & SEPAHRS_ERROR_PARAMS), "SEPAHRS_ERROR_PARAMS", "out_quaternion_6d in the heading-offset form");
    for (k = 0; k < N; ++k) {
        status = sepahrs_update(&twin, gyr + 3 * k, acc + 3 * k, mag + 3 * k, dt[k]);
        expect(sepahrs_get_quaternion_6d(&twin, q_6d_now) == SEPAHRS_OK &&
                   memcmp(q_6d + 4 * k, q_6d_now, sizeof q_6d_now) == 0 && statuses[k] == status,
               "a row's 6D quaternion not sepahrs_get_quaternion_6d's after the sample",
               "out_quaternion_6d in the heading-offset form");
    }
    expect(memcmp(&twin, &state, sizeof state) == 0, "the state not the per-sample updates'",
           "out_quaternion_6d in the heading-offset form");

    memcpy(&before, &state, sizeof state);
    sepahrs_get_quaternion_6d(&state, q_6d_now);
    returned = sepahrs_update_batch(&state, N, NULL, acc, mag, dt, q, q_6d, bias, statuses);
    expect(returned == SEPAHRS_ERROR_PARAMS, "not SEPAHRS_ERROR_PARAMS", "gyr NULL in the heading-offset form");
    expect(memcmp(&before, &state, sizeof state) == 0, "the state changed", "gyr NULL in the heading-offset form");
    expect_refused_rows(&state, q, q_6d, q_6d_now, bias, statuses, "gyr NULL in the heading-offset form");
    if (failures == 0) {
        printf("batch_arguments_driver: ok\n");
    }
    return failures == 0 ? 0 : 1;
}
