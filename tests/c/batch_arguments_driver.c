/*
 * sepahrs_update_batch's array arguments (tests/test_bad_input.py builds and runs it, in either precision):
 *   - gyr, acc or dt NULL with n > 0: SEPAHRS_ERROR_PARAMS returned and as every row's status, the rows'
 *     quaternion and bias the unchanged state's, the state itself unchanged (it was a NULL read);
 *   - n = 0 with every array NULL: SEPAHRS_OK, nothing changed;
 *   - after a refused call the same state runs a batch with the arrays as usual.
 * Prints "batch_arguments_driver: ok" and exits 0, or prints the first failure and exits 1.
 */
#include <stdio.h>
#include <string.h>

#include "sepahrs.h"

#define N 4

static int failures;

static void expect(int condition, const char *what, const char *case_name)
{
    if (!condition) {
        printf("%s: %s\n", case_name, what);
        ++failures;
    }
}

int main(void)
{
    static const char *const NAMES[3] = {"gyr NULL", "acc NULL", "dt NULL"};
    sepahrs_real gyr[3 * N], acc[3 * N], mag[3 * N], dt[N], q[4 * N], bias[3 * N], q_now[4], bias_now[3];
    sepahrs_status statuses[N], returned;
    sepahrs_params params;
    sepahrs_state state, before;
    int k, missing;
    sepahrs_default_params(&params);
    if (sepahrs_init(&state, &params) != SEPAHRS_OK) {
        printf("sepahrs_init failed\n");
        return 1;
    }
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
    for (k = 0; k < 20; ++k) { /* an initialised state with a bias and an attitude of its own */
        sepahrs_update_batch(&state, N, gyr, acc, mag, dt, NULL, NULL, NULL);
    }
    sepahrs_get_quaternion(&state, q_now);
    sepahrs_get_bias(&state, bias_now);
    for (missing = 0; missing < 3; ++missing) {
        memset(q, 0, sizeof q);
        memset(bias, 0, sizeof bias);
        memset(statuses, 0, sizeof statuses);
        memcpy(&before, &state, sizeof state);
        returned = sepahrs_update_batch(&state, N, missing == 0 ? NULL : gyr, missing == 1 ? NULL : acc, mag,
                                        missing == 2 ? NULL : dt, q, bias, statuses);
        expect(returned == SEPAHRS_ERROR_PARAMS, "not SEPAHRS_ERROR_PARAMS", NAMES[missing]);
        expect(memcmp(&before, &state, sizeof state) == 0, "the state changed", NAMES[missing]);
        for (k = 0; k < N; ++k) {
            expect(statuses[k] == SEPAHRS_ERROR_PARAMS, "a row's status not SEPAHRS_ERROR_PARAMS", NAMES[missing]);
            expect(memcmp(q + 4 * k, q_now, sizeof q_now) == 0, "a row's quaternion not the state's", NAMES[missing]);
            expect(memcmp(bias + 3 * k, bias_now, sizeof bias_now) == 0, "a row's bias not the state's",
                   NAMES[missing]);
        }
    }
    memcpy(&before, &state, sizeof state);
    expect(sepahrs_update_batch(&state, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL) == SEPAHRS_OK, "not SEPAHRS_OK",
           "n = 0, every array NULL");
    expect(memcmp(&before, &state, sizeof state) == 0, "the state changed", "n = 0, every array NULL");
    returned = sepahrs_update_batch(&state, N, gyr, acc, mag, dt, q, bias, statuses);
    expect(!(returned & SEPAHRS_ERROR_PARAMS) && memcmp(&before, &state, sizeof state) != 0,
           "the batch after a refused one did not run", "the arrays again");
    if (failures == 0) {
        printf("batch_arguments_driver: ok\n");
    }
    return failures == 0 ? 0 : 1;
}
