/*
 * sepahrs: separated-channel AHRS, the C99 runtime over the generated kernels.
 *
 * A parameter struct, a state struct, init, a per-sample and a batch update,
 * and getters. No allocation, no hidden state; only <math.h>, <stddef.h>,
 * <stdint.h> and <string.h>.
 *
 * Build: compile sepahrs.c with generated/c/sepahrs_kernels_double.c, or with
 * -DSEPAHRS_FLOAT and generated/c/sepahrs_kernels_float.c for single precision.
 *
 * Conventions (as in the paper and the generated kernels):
 *   n = ENU (east, magnetic north, up), b = sensor axes.
 *   DCM C = C_{n->b} (v_b = C v_n), stored column-major: dcm[3*j + i] = C[i][j];
 *   its columns are east, north and up in body axes.
 *   Quaternion [w x y z], scalar first, rotating body -> ENU (v_n = R(q) v_b,
 *   as BROAD's reference); R(q) = C^T.
 *   Euler angles (2): [heading A (clockwise from magnetic north), pitch (about
 *   body X), roll (about body Y)] in rad.
 *   Units: gyroscope rad/s, accelerometer m/s^2 (reads +g along up at rest),
 *   magnetometer any unit (the field reference H, Z in the same unit), dt s.
 *
 * Per sample, sepahrs_update picks one generated kernel:
 *   accelerometer and magnetometer accepted -> sepahrs_update_<form>_<scheme> (9D)
 *   magnetometer missing or rejected        -> sepahrs_update_<form>_6d
 *   accelerometer rejected                  -> sepahrs_predict_<form> (gyroscope only)
 *
 * Bad input (the Python runtime behaves identically):
 *   - gyroscope with a NaN or inf component, dt <= 0, dt not finite or
 *     dt > dt_max: SEPAHRS_SAMPLE_REJECTED, the state is unchanged.
 *   - |gyroscope component| > gyr_saturation: SEPAHRS_GYR_SATURATED, the
 *     component is clipped to +-gyr_saturation and integrated.
 *   - accelerometer with a NaN or inf component, |a|^2 <= 1e-24 (zero) or
 *     overflowing, or | |a| / g - 1 | > acc_rejection: SEPAHRS_ACC_REJECTED,
 *     gyroscope-only prediction (the magnetometer is not used either).
 *   - magnetometer NULL or with a NaN or inf component (a NaN row marks a
 *     missing sample in a batch): SEPAHRS_MAG_MISSING, 6D update.
 *   - magnetometer zero, nearly parallel to the accelerometer (the sine of
 *     the angle between them <= mag_min_horizontal: no heading information),
 *     or so large that |a|^2 |m|^2 overflows: SEPAHRS_MAG_REJECTED, 6D update. Assessed only when the accelerometer is
 *     accepted (the magnetometer is unused otherwise).
 *   - a kernel result that is not a valid attitude (NaN, inf, or a column or
 *     quaternion collapsed by overflow; its squared norm must be 3 for the DCM
 *     and 1 for the quaternion, to +-0.25): SEPAHRS_SAMPLE_REJECTED, the
 *     state is unchanged.
 * So the state never becomes NaN, and the DCM stays orthonormal (each kernel
 * ends with Gram-Schmidt keeping column 3, the quaternion ones with a normalisation).
 *
 * Initialisation: the first accepted sample with an accepted accelerometer
 * aligns the attitude without integrating its gyroscope reading:
 *   - with an accepted magnetometer, by (8)-(9) (sepahrs_dcm_from_accel_mag),
 *     which also gives the field reference [H, Z] when it is estimated;
 *   - without, the tilt from the accelerometer and an arbitrary heading (the
 *     body axis most perpendicular to the accelerometer is taken as north).
 *     The first later sample with an accepted magnetometer is then a 6D update
 *     followed by a heading alignment by (8)-(9) about the estimated up (the
 *     tilt is kept, so a 9D run's tilt still equals the 6D run's under separation),
 *     which also gives the field reference when it is estimated.
 * Until the first alignment every status carries SEPAHRS_NOT_INITIALISED and
 * the attitude is the identity.
 */
#ifndef SEPAHRS_H
#define SEPAHRS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The one precision switch: define SEPAHRS_FLOAT for float, double otherwise. */
#ifdef SEPAHRS_FLOAT
typedef float sepahrs_real;
#else
typedef double sepahrs_real;
#endif

/* Status: bit flags of one sample, OR-ed over the samples of a batch. */
typedef uint32_t sepahrs_status;
enum {
    SEPAHRS_OK = 0,                 /* the sample was used in full */
    SEPAHRS_ACC_REJECTED = 1,       /* accelerometer not used: gyroscope-only prediction */
    SEPAHRS_MAG_REJECTED = 2,       /* magnetometer zero or parallel to the accelerometer: 6D update */
    SEPAHRS_MAG_MISSING = 4,        /* magnetometer NULL or not finite: 6D update */
    SEPAHRS_GYR_SATURATED = 8,      /* gyroscope clipped to +-gyr_saturation */
    SEPAHRS_SAMPLE_REJECTED = 16,   /* gyroscope or dt invalid, or kernel result invalid: state unchanged */
    SEPAHRS_NOT_INITIALISED = 32,   /* no attitude yet (no accepted accelerometer so far) */
    SEPAHRS_ERROR_PARAMS = 64       /* sepahrs_init: invalid parameters; returned by every later update */
};

/* Correction scheme of the 9D update. */
typedef enum {
    SEPAHRS_SCHEME_UNSEPARATED = 0, /* the paper's baseline, (14) then (15): the magnetometer also tilts */
    SEPAHRS_SCHEME_COLUMNS = 1,     /* method 1: column 3 from (14), column 2 from (15); DCM only */
    SEPAHRS_SCHEME_ORTHOGONAL = 2   /* method 2: the horizontal field corrects the heading only */
} sepahrs_scheme;

/* Attitude form the state is kept and integrated in. */
typedef enum {
    SEPAHRS_ATTITUDE_DCM = 0,
    SEPAHRS_ATTITUDE_QUATERNION = 1
} sepahrs_attitude;

/* Parameters; sepahrs_default_params sets the defaults given here. */
typedef struct {
    sepahrs_scheme scheme;          /* default SEPAHRS_SCHEME_ORTHOGONAL */
    sepahrs_attitude attitude;      /* default SEPAHRS_ATTITUDE_DCM; COLUMNS needs the DCM */
    sepahrs_real tau_acc;           /* s, accelerometer time constant, > 0 (INFINITY: no correction); default 3.0 */
    sepahrs_real tau_mag;           /* s, magnetometer time constant, > 0 (INFINITY: no correction); default 9.0 */
    int use_raw_gains;              /* 0: gains k I with k = 1 - exp(-dt / tau) (default); 1: gain_acc, gain_mag */
    sepahrs_real gain_acc[9];       /* K_a, 3x3 column-major, entries in [-1, 1], used if use_raw_gains; default 0 */
    sepahrs_real gain_mag[9];       /* K_m, 3x3 column-major, entries in [-1, 1], used if use_raw_gains; default 0 */
    int estimate_field;             /* 1: H, Z from the aligning sample (default); 0: field_horizontal, field_up */
    sepahrs_real field_horizontal;  /* H, mag units, > 0, used if !estimate_field; default 0 */
    sepahrs_real field_up;          /* Z, mag units (< 0 in the north), used if !estimate_field; default 0 */
    sepahrs_real gravity;           /* g, m/s^2, > 0; default 9.81 */
    sepahrs_real acc_rejection;     /* max | |a| / g - 1 | of an accepted accelerometer, > 0 (INFINITY: off);
                                       default 0.5 */
    sepahrs_real mag_min_horizontal;/* min sine of the angle between magnetometer and accelerometer, [0, 1);
                                       default 0.1 (5.7 deg) */
    sepahrs_real gyr_saturation;    /* rad/s, > 0 (INFINITY: off); default 34.9, just below 2000 deg/s, so that
                                       a 2000 deg/s gyroscope's pinned readings are flagged */
    sepahrs_real dt_max;            /* s, largest accepted dt, > 0 (INFINITY: off); default 1.0 */
} sepahrs_params;

/* State; read it through the getters, change it only through sepahrs_init and the updates. */
typedef struct {
    sepahrs_params params;          /* copy of the validated parameters */
    sepahrs_real attitude[9];       /* DCM (column-major), or quaternion [w x y z] in attitude[0..3] */
    sepahrs_real field_horizontal;  /* H in use, mag units (0 until estimated) */
    sepahrs_real field_up;          /* Z in use, mag units (0 until estimated) */
    sepahrs_real gain_acc[9];       /* K_a in use, column-major */
    sepahrs_real gain_mag[9];       /* K_m in use, column-major */
    sepahrs_real gain_dt;           /* s, dt the gains were computed for (0: not yet) */
    int configured;                 /* 1 after a successful sepahrs_init */
    int initialised;                /* 1 once the tilt is aligned */
    int heading_aligned;            /* 1 once aligned by (8)-(9) with a magnetometer */
} sepahrs_state;

/* Writes the documented defaults into *params. */
void sepahrs_default_params(sepahrs_params *params);

/* Validates *params and resets *state to "not initialised" with those parameters.
 * Returns SEPAHRS_OK, or SEPAHRS_ERROR_PARAMS if a parameter is out of its
 * documented range (then every update of *state returns SEPAHRS_ERROR_PARAMS). */
sepahrs_status sepahrs_init(sepahrs_state *state, const sepahrs_params *params);

/* One sample: gyr[3] rad/s, acc[3] m/s^2, mag[3] mag units or NULL, dt s since
 * the previous sample. Returns the status flags of the sample. */
sepahrs_status sepahrs_update(sepahrs_state *state, const sepahrs_real gyr[3], const sepahrs_real acc[3],
                              const sepahrs_real *mag, sepahrs_real dt);

/* n samples, each as sepahrs_update: gyr, acc and mag are row-major n x 3
 * (mag NULL: all missing; a row with a NaN: that sample missing), dt[n] s.
 * Writes the quaternion after each sample to out_quaternion (n x 4, row-major)
 * and its status to out_status (n), each unless NULL. Returns the OR of the statuses. */
sepahrs_status sepahrs_update_batch(sepahrs_state *state, size_t n, const sepahrs_real *gyr, const sepahrs_real *acc,
                                    const sepahrs_real *mag, const sepahrs_real *dt,
                                    sepahrs_real *out_quaternion, sepahrs_status *out_status);

/* The attitude as a quaternion [w x y z] (body -> ENU). */
void sepahrs_get_quaternion(const sepahrs_state *state, sepahrs_real quaternion[4]);

/* The attitude as the DCM C_{n->b}, column-major. */
void sepahrs_get_dcm(const sepahrs_state *state, sepahrs_real dcm[9]);

/* The attitude as Euler angles (2) [heading, pitch, roll], rad. */
void sepahrs_get_euler(const sepahrs_state *state, sepahrs_real euler[3]);

#ifdef __cplusplus
}
#endif

#endif /* SEPAHRS_H */
