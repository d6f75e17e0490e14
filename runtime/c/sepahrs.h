/*
 * sepahrs: separated-channel AHRS, the C99 runtime over the generated kernels.
 *
 * A parameter struct, a state struct, init, a per-sample and a batch update,
 * and getters. No allocation, no hidden state; only <math.h>, <stddef.h>,
 * <stdint.h> and <string.h>.
 *
 * Build: compile sepahrs.c with generated/c/sepahrs_kernels_double.c, or with
 * -DSEPAHRS_FLOAT and generated/c/sepahrs_kernels_float.c for single precision;
 * generated/c must be on the include path (this header includes sepahrs_kernels.h
 * for the sizes of the filter's vectors). To link one filter kernel instead of all
 * five (a firmware with --gc-sections: ~20 KB less), also define
 * SEPAHRS_ONLY_ATTITUDE (SEPAHRS_ATTITUDE_DCM or _QUATERNION) and/or
 * SEPAHRS_ONLY_SCHEME (e.g. SEPAHRS_SCHEME_ORTHOGONAL); sepahrs_init then refuses
 * the other forms and schemes with SEPAHRS_ERROR_PARAMS.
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
 * The filter is multi-rate (beyond the paper, derive/extended.py). Every sample,
 * sepahrs_update calls sepahrs_filter_predict_<attitude> (the gyroscope step, the
 * accelerometer low-pass and the interval's sums of gyroscope steps and accelerometer
 * samples; its _carrying_mag variant on a sample without a magnetometer carries the latest
 * magnetometer sample into the body frame of this one). Once the time since the last
 * correction reaches correction_period (default 0.1 s), that sample also runs
 * sepahrs_filter_correct_<attitude>_<scheme> (rest detection, bias, the accelerometer
 * and magnetometer stages, the field monitor) with the gains for that interval T
 * (k = 1 - exp(-T / tau)), the interval's mean rate and mean accelerometer (rest detection,
 * gating), the low-passed accelerometer and the interval's latest magnetometer sample.
 * correction_period = 0 corrects on every sample. In order:
 *   - rest detection: the interval's mean gyroscope and accelerometer stay within
 *     rest_gyr_th and rest_acc_th of their low-passed values (time constant tau_rest) for
 *     rest_min_time;
 *   - gyroscope bias: at rest the bias follows the low-passed rate (tau_rest_bias);
 *     in motion it integrates the accelerometer's rotation error (tau_bias); it
 *     is clipped to bias_clip and subtracted before the prediction;
 *   - prediction: the exact step (Rodrigues / quaternion exponential) with gyr - bias,
 *     its sines and cosines as Taylor series exact to rounding for step angles up to 1 rad
 *     (no library call per sample);
 *   - accelerometer: a 2nd-order low-pass with Butterworth damping (tau_acc) run in the
 *     gyro-propagated frame, so linear acceleration averages out, then the
 *     paper's accelerometer stage (14) with K_a = k_a I (tau_acc_stage) toward the low-pass
 *     output extrapolated T / 2 along its rate (y + (T / 2) dy/dt: the correction holds for
 *     the next interval, aimed at its middle), skipped when the interval's mean accelerometer
 *     has | |a| / g - 1 | > acc_rejection;
 *   - magnetometer: a field monitor compares the field [H, Z] seen in the
 *     accelerometer-corrected frame with the reference it learns online
 *     (tau_field_reference); a departure by mag_norm_th (relative norm) or
 *     mag_dip_th (dip angle) is a disturbance: the heading correction stops for
 *     up to max_rejection_time, then runs at long_rejection_weight; a disturbed
 *     field that stays consistent for new_field_time becomes the reference;
 *     then the scheme's magnetometer stage with K_m = k_m I (tau_mag) and the reference.
 * Separation holds over whole recordings: nothing the magnetometer sees reaches
 * the bias, the rest detector or the accelerometer stage, so with the COLUMNS
 * and ORTHOGONAL schemes the tilt of a 9D run equals the 6D run's (bit for bit
 * for the DCM). The paper's plain filter ("paper mode"): tau_acc = 0,
 * tau_acc_stage = 3, tau_bias = INFINITY, rest_min_time = INFINITY,
 * mag_rejection = 0, tau_field_reference = INFINITY, correction_period = 0 (the
 * generated sepahrs_update_* kernels compute the same, to rounding).
 *
 * Bad input (the Python runtime behaves identically):
 *   - gyroscope with a NaN or inf component, dt <= 0, dt not finite or
 *     dt > dt_max: SEPAHRS_SAMPLE_REJECTED, the state is unchanged.
 *   - |gyroscope component| > gyr_saturation: SEPAHRS_GYR_SATURATED, the
 *     component is clipped to +-gyr_saturation, then used; a step angle
 *     |gyr - bias| dt above 1 rad (a gap of missing samples while turning): the
 *     rate less the bias is scaled down to it, SEPAHRS_GYR_SATURATED.
 *   - accelerometer with a NaN or inf component, a component beyond +-acc_max,
 *     |a|^2 <= 1e-24 (zero) or overflowing: SEPAHRS_ACC_REJECTED; the kernels get zeros with acc_valid = 0:
 *     the low-pass takes its own output as the sample (no new information); on a correction sample,
 *     no accelerometer stage, the rest detector and the bias hold; the magnetometer still corrects
 *     the heading. The kernel's gate
 *     (| |a| / g - 1 | > acc_rejection: acc_weight = 0) also sets
 *     SEPAHRS_ACC_REJECTED (the low-pass then still takes the sample).
 *   - magnetometer NULL or with a NaN or inf component (a NaN row marks a
 *     missing sample in a batch): SEPAHRS_MAG_MISSING; the interval's latest accepted sample (carried)
 *     serves the next correction; an interval without one gives the correction zeros with mag_valid = 0:
 *     no magnetometer stage, the field monitor holds.
 *   - magnetometer zero (|m|^2 <= 1e-24), nearly parallel to the up vector (the
 *     sine of the angle between them <= mag_min_horizontal: no heading
 *     information), or so large that |u|^2 |m|^2 overflows: SEPAHRS_MAG_REJECTED, no magnetometer
 *     stage. Checked for the interval's latest sample at each correction, against the predicted up
 *     (the flag is then held with the correction's others until the next one); before the heading is
 *     aligned, on every sample: against the accelerometer at the aligning sample, against the estimated
 *     up before the sample's step and again after it for a late heading alignment. This check sees one
 *     sample; disturbances of the field (a magnet, iron) are the field monitor's:
 *     SEPAHRS_MAG_DISTURBED.
 *   - a kernel result that is not a valid state (an attitude that is not orthonormal to rounding: each
 *     entry of C^T C - I, or |q|^2 - 1, within 1e-12 in double and 1e-5 in float, NaN and inf failing;
 *     or a bias or monitor whose sum is not finite: a NaN or inf entry, or an overflow), as extreme
 *     inputs can produce: SEPAHRS_SAMPLE_REJECTED; a prediction's leaves the state unchanged, a
 *     correction's leaves the sample's prediction (the next interval starts).
 * So the state never becomes NaN, and the DCM stays orthonormal (a prediction is
 * an exact rotation; each correction kernel ends with Gram-Schmidt keeping column 3
 * and c1 = c2 x c3, the quaternion ones with a normalisation).
 *
 * Initialisation: the first accepted sample with an accepted accelerometer
 * aligns the attitude without integrating its gyroscope reading, and starts
 * the filter: bias 0; low-pass at rest on the sample (output = acc); rest
 * detector's low-passed rate = the sample's rate, low-passed acc = acc, rest
 * time 0; the field monitor's reference and candidate = [H, Z], timers 0.
 *   - with an accepted magnetometer, by (8)-(9) (sepahrs_dcm_from_accel_mag),
 *     which also gives [H, Z] when the field is estimated (else the given one);
 *   - without, the tilt from the accelerometer and an arbitrary heading (the
 *     body axis most perpendicular to the accelerometer is taken as north).
 *     The first later sample with an accepted magnetometer (checked before and
 *     after the step) is then filtered without it and followed by a heading
 *     alignment by (8)-(9) about the estimated up (column 3 kept bit for bit, so a 9D run's tilt still equals
 *     the 6D run's under separation), which sets the field monitor's reference. If the magnetometer fails the
 *     check after the step, or the alignment gives no valid attitude: SEPAHRS_MAG_REJECTED, the sample's
 *     filter step is kept and the heading stays pending.
 * Until the first alignment every status carries SEPAHRS_NOT_INITIALISED and
 * the attitude is the identity.
 *
 * Sizes (x86-64, gcc; runtime/c/example.c prints them, tests/test_runtime.py checks them):
 *   sizeof(sepahrs_params) = 248 bytes in double, 128 in float;
 *   sizeof(sepahrs_state) = 800 bytes in double, 412 in float (the parameters, attitude, bias,
 *   monitor, tuning, the cached dt and interval, the correction interval's time, latest
 *   magnetometer sample and status, and five int flags).
 */
#ifndef SEPAHRS_H
#define SEPAHRS_H

#include <stddef.h>
#include <stdint.h>

#include "sepahrs_kernels.h"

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
    SEPAHRS_ACC_REJECTED = 1,       /* accelerometer invalid, or gated by acc_rejection: no accelerometer stage */
    SEPAHRS_MAG_REJECTED = 2,       /* magnetometer zero or parallel to the up vector: no magnetometer stage */
    SEPAHRS_MAG_MISSING = 4,        /* magnetometer NULL or not finite: no magnetometer stage */
    SEPAHRS_GYR_SATURATED = 8,      /* gyroscope clipped to +-gyr_saturation, or its step angle to 1 rad */
    SEPAHRS_SAMPLE_REJECTED = 16,   /* gyroscope or dt invalid, or kernel result invalid: state unchanged (a
                                       correction's: its prediction kept) */
    SEPAHRS_NOT_INITIALISED = 32,   /* no attitude yet (no accepted accelerometer so far) */
    SEPAHRS_ERROR_PARAMS = 64,      /* sepahrs_init: invalid parameters; returned by every later update */
    SEPAHRS_MAG_DISTURBED = 128,    /* the field monitor sees a disturbance: heading correction stopped or weighted */
    SEPAHRS_AT_REST = 256           /* the rest detector sees the sensor still: the bias follows the rate */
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

/* Parameters; sepahrs_default_params sets the defaults given here (the defaults of the
 * filter come from a sweep on BROAD). A time constant tau of a correction gives the factor
 * k = 1 - exp(-T / tau) per correction interval T (dt with correction_period = 0) unless said
 * otherwise; INFINITY is allowed where stated. */
typedef struct {
    sepahrs_scheme scheme;          /* default SEPAHRS_SCHEME_ORTHOGONAL */
    sepahrs_attitude attitude;      /* default SEPAHRS_ATTITUDE_DCM; COLUMNS needs the DCM */
    /* accelerometer */
    sepahrs_real tau_acc;           /* s, time constant of the accelerometer's 2nd-order low-pass (Butterworth
                                       damping, cutoff sqrt(2) / (2 pi tau_acc) Hz), finite, >= 0; 0 (or
                                       tau_acc <= 2 dt) disables it: then each correction sees only the
                                       interval's last sample, so use correction_period = 0; default 3.0 */
    sepahrs_real tau_acc_stage;     /* s, the accelerometer stage: K_a = (1 - exp(-T / tau_acc_stage)) I,
                                       > 0 (INFINITY: no correction); default 0.01 (the low-pass sets the
                                       bandwidth; with tau_acc = 0 use ~3) */
    sepahrs_real acc_rejection;     /* | |a| / g - 1 | beyond which the accelerometer stage is skipped, > 0;
                                       default INFINITY (off): with the low-pass, gating removes samples
                                       selectively so linear acceleration no longer averages out and the tilt
                                       is biased (BROAD trials 15 and 30: inclination ~0.5 / 1.2 deg without,
                                       13 / 12 deg with gating) */
    sepahrs_real acc_max;           /* m/s^2, largest |accelerometer component| of a valid sample, > 0 (INFINITY:
                                       off); default 160 (16 g and a little): beyond, the sample is invalid,
                                       so that a garbage reading cannot swamp the low-pass for minutes */
    /* magnetometer */
    sepahrs_real tau_mag;           /* s, K_m = (1 - exp(-T / tau_mag)) I, > 0 (INFINITY: no correction);
                                       default 20.0 */
    int use_raw_gains;              /* 0: K_a, K_m from tau_acc_stage, tau_mag (default); 1: gain_acc, gain_mag */
    sepahrs_real gain_acc;          /* k_a of K_a = k_a I per correction, in [0, 1], used if use_raw_gains; default 0 */
    sepahrs_real gain_mag;          /* k_m of K_m = k_m I per correction, in [0, 1], used if use_raw_gains; default 0 */
    /* gyroscope bias */
    sepahrs_real tau_bias;          /* s, bias integral in motion: k_bias = k_a / tau_bias rad/s per rad of
                                       accelerometer error (the stage's correction over tau_bias, for any
                                       correction interval; raw gains too), > 0 (INFINITY: no bias estimation
                                       in motion); default 300 */
    sepahrs_real bias_clip;         /* rad/s, largest |bias component| estimated, >= 0 (0: no bias estimation);
                                       default 0.0349 (2 deg/s) */
    /* rest detection */
    sepahrs_real tau_rest;          /* s, low-pass of the rest detector's gyroscope and accelerometer, > 0;
                                       default 0.5 */
    sepahrs_real rest_gyr_th;       /* rad/s, largest deviation of the rate from its low-pass at rest, >= 0;
                                       default 0.0349 (2 deg/s) */
    sepahrs_real rest_acc_th;       /* m/s^2, largest deviation of acc from its low-pass at rest, >= 0; default 0.5 */
    sepahrs_real rest_min_time;     /* s, stillness needed before the bias follows the rate, > 0
                                       (INFINITY: no rest detection); default 1.5 */
    sepahrs_real tau_rest_bias;     /* s, at rest the bias is low-passed toward the low-passed rate, > 0;
                                       default 10 */
    /* magnetic disturbance rejection */
    int mag_rejection;              /* 1: the field monitor rejects disturbances (default); 0: off (as thresholds
                                       INFINITY: the reference is still learned, see tau_field_reference) */
    sepahrs_real mag_norm_th;       /* relative deviation of |[H, Z]| from the reference's that is a disturbance,
                                       > 0 (INFINITY: off); default 0.1 */
    sepahrs_real mag_dip_th;        /* rad, deviation of the dip angle that is a disturbance, > 0 (pi/2 or more,
                                       INFINITY included: off; the kernel gets its sine); default 0.1745 (10 deg) */
    sepahrs_real tau_field_reference; /* s, low-pass of the field reference toward undisturbed fields (and of a
                                       candidate new field), > 0 (INFINITY: the reference stays the initial,
                                       estimated or given, field); default 10 */
    sepahrs_real new_field_time;    /* s, a disturbed field consistent with itself this long becomes the reference,
                                       > 0 (INFINITY: never); default 20 */
    sepahrs_real max_rejection_time;/* s, longest full stop of the heading correction while disturbed, >= 0
                                       (INFINITY: until the field is undisturbed or adopted); default 60 */
    sepahrs_real long_rejection_weight; /* factor on K_m while disturbed beyond max_rejection_time, [0, 1];
                                       default 0.5 */
    /* field, gravity, input checks */
    int estimate_field;             /* 1: H, Z from the sample aligning the heading (default); 0: field_horizontal,
                                       field_up; either way the initial reference of the field monitor */
    sepahrs_real field_horizontal;  /* H, mag units, > 0, used if !estimate_field; default 0 */
    sepahrs_real field_up;          /* Z, mag units (< 0 in the north), used if !estimate_field; default 0 */
    sepahrs_real gravity;           /* g, m/s^2, > 0; default 9.81 */
    sepahrs_real mag_min_horizontal;/* min sine of the angle between magnetometer and up vector, [0, 1);
                                       default 0.1 (5.7 deg) */
    sepahrs_real gyr_saturation;    /* rad/s, > 0 (INFINITY: off); default 34.9, just below 2000 deg/s, so that
                                       a 2000 deg/s gyroscope's pinned readings are flagged */
    sepahrs_real dt_max;            /* s, largest accepted dt, > 0 (INFINITY: off); default 1.0 */
    /* multi-rate */
    sepahrs_real correction_period; /* s, the corrections run on the first sample at which the time since the
                                       last correction reaches this, finite, >= 0 (0: every sample); default
                                       0.1 (10 Hz): on BROAD as accurate as every sample (the interval means
                                       and the aimed accelerometer stage), at a third of the instructions per
                                       update (README, "Multi-rate") */
} sepahrs_params;

/* State; read it through the getters, change it only through sepahrs_init and the updates. */
typedef struct {
    sepahrs_params params;          /* copy of the validated parameters */
    sepahrs_real attitude[9];       /* DCM (column-major), or quaternion [w x y z] in attitude[0..3] */
    sepahrs_real bias[3];           /* rad/s, estimated gyroscope bias */
    sepahrs_real monitor[SEPAHRS_MONITOR_SIZE]; /* the filter's memory, layout SEPAHRS_MONITOR_* (low-pass,
                                       rest detector, field reference [H, Z] in mag units, candidate, timers) */
    sepahrs_real tuning[SEPAHRS_TUNING_SIZE];   /* the kernels' tuning, layout SEPAHRS_TUNING_*: the low-pass
                                       coefficients for tuning_dt, the gains, g and thresholds for
                                       tuning_interval */
    sepahrs_real tuning_dt;         /* s, the sample dt of the low-pass coefficients (0: not yet) */
    int step_may_exceed;            /* 1 if a step of tuning_dt can exceed the kernels' largest step angle */
    sepahrs_real tuning_interval;   /* s, the correction interval of the gains (0: not yet) */
    sepahrs_real interval_time;     /* s, time since the last correction */
    sepahrs_real mag_latest[3];     /* the interval's latest magnetometer sample, in the body frame of the last
                                       sample, if has_mag_latest */
    int has_mag_latest;             /* 1 if the interval has had an accepted magnetometer sample */
    sepahrs_status correction_status; /* the last correction's SEPAHRS_ACC_REJECTED (gate), MAG_DISTURBED and
                                       AT_REST, returned by the samples until the next correction */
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

/* The estimated gyroscope bias, rad/s (subtracted from the gyroscope before the prediction). */
void sepahrs_get_bias(const sepahrs_state *state, sepahrs_real bias[3]);

#ifdef __cplusplus
}
#endif

#endif /* SEPAHRS_H */
