/*
 * A ctypes-friendly wrapper of the runtime for bench/float_accuracy.py: one static estimator, inputs and
 * outputs in double whatever the precision it is built with (-DSEPAHRS_FLOAT: the float runtime), so the
 * float and double builds are driven by the same Python code. Not part of the runtime.
 */
#include <math.h>
#include <stddef.h>

#include "sepahrs.h"
#include "sepahrs_checks.h"

static sepahrs_state state;

/* The parameter sets of shim_init. */
enum { MODE_DEFAULT, MODE_NO_LOWPASS, MODE_PAPER };

/* sepahrs_init with scheme and attitude form as in sepahrs.h and the parameters of `mode`: the defaults;
 * the defaults without the accelerometer low-pass (tau_acc = 0, tau_acc_stage = 3 s as docs/parameters.md advises);
 * or the paper's plain filter (the model's paper mode preset, sepahrs_paper_mode_params). */
int shim_init(int scheme, int attitude, int mode)
{
    sepahrs_params params;
    if (mode == MODE_PAPER) {
        sepahrs_paper_mode_params(&params);
    } else {
        sepahrs_default_params(&params);
    }
    if (mode == MODE_NO_LOWPASS) {
        params.tau_acc = 0;
        params.tau_acc_stage = 3;
    }
    params.scheme = (sepahrs_scheme)scheme;
    params.attitude = (sepahrs_attitude)attitude;
    return (int)sepahrs_init(&state, &params);
}

static void to_real(const double *in, sepahrs_real *out)
{
    int i;
    for (i = 0; i < 3; ++i) {
        out[i] = (sepahrs_real)in[i];
    }
}

/* max |C^T C - I| of the DCM getter, in double (tests/fuzz/sepahrs_checks.h). */
static double orthonormality_error(void)
{
    sepahrs_real C[9];
    sepahrs_get_dcm(&state, C);
    return dcm_orthonormality_error(C);
}

/* n samples (row-major n x 3; a mag row with a NaN: missing), quaternions to out_q (n x 4), and the running
 * maxima stats[0] = max |C^T C - I| and stats[1] = max | |q| - 1 | over the samples (both in double). */
void shim_run(size_t n, const double *gyr, const double *acc, const double *mag, const double *dt, double *out_q,
              double *stats)
{
    sepahrs_real g[3], a[3], m[3], q[4];
    size_t k;
    int i;
    for (k = 0; k < n; ++k) {
        double norm = 0.0;
        to_real(gyr + 3 * k, g);
        to_real(acc + 3 * k, a);
        to_real(mag + 3 * k, m);
        sepahrs_update(&state, g, a, isnan(mag[3 * k]) ? NULL : m, (sepahrs_real)dt[k]);
        sepahrs_get_quaternion(&state, q);
        for (i = 0; i < 4; ++i) {
            out_q[4 * k + i] = (double)q[i];
            norm += (double)q[i] * (double)q[i];
        }
        stats[0] = fmax(stats[0], orthonormality_error());
        stats[1] = fmax(stats[1], fabs(sqrt(norm) - 1.0));
    }
}
