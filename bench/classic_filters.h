/*
 * Madgwick's and Mahony's MARG filters (C, float, as they are embedded), for bench/classic_driver.c (instruction
 * counts) and embedded/classic_update.c (Cortex-M4F size and stack). Each is the algorithm of the ahrs 0.4.0
 * package, the one bench/accuracy.py scores on BROAD, written here in C: the same equations, in the same order
 * (bench/tradeoff.py checks that the outputs agree), equation numbers of Madgwick's 2010 report and Mahony's 2008
 * paper as ahrs cites them. Gains: accuracy.py's, Madgwick beta 0.12; Mahony Kp 0.74, Ki 0.0012. A sample without
 * a field, which ahrs would give its IMU update, is not corrected here (the benches' samples all have one).
 */
#ifndef CLASSIC_FILTERS_H
#define CLASSIC_FILTERS_H

#include <math.h>

#define MADGWICK_BETA 0.12f
#define MAHONY_KP 0.74f
#define MAHONY_KI 0.0012f

typedef struct {
    float q[4];    /* [w x y z] */
    float bias[3]; /* rad/s, Mahony's integral term */
} classic_filter;

/* The updates' linkage: static for the driver; the firmware's classic_filters.c defines CLASSIC_LINKAGE empty
 * (extern), and its caller defines CLASSIC_DECLARATIONS to see them declared only. */
#ifndef CLASSIC_LINKAGE
#define CLASSIC_LINKAGE static
#endif

#ifdef CLASSIC_DECLARATIONS
void madgwick_update(classic_filter *filter, const float gyr[3], const float acc[3], const float mag[3], float dt);
void mahony_update(classic_filter *filter, const float gyr[3], const float acc[3], const float mag[3], float dt);
#else

static float norm3(const float v[3])
{
    return sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* p (x) q */
static void quaternion_product(const float p[4], const float q[4], float out[4])
{
    out[0] = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3];
    out[1] = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2];
    out[2] = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1];
    out[3] = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0];
}

/* q <- (q + q_dot dt) / |q + q_dot dt| */
static void quaternion_integrated(float q[4], const float q_dot[4], float dt)
{
    float n = 0.0f;
    int i;
    for (i = 0; i < 4; ++i) {
        q[i] += q_dot[i] * dt;
        n += q[i] * q[i];
    }
    n = 1.0f / sqrtf(n);
    for (i = 0; i < 4; ++i) {
        q[i] *= n;
    }
}

/* q_dot = 0.5 q (x) [0, rate] */
static void quaternion_rate(const float q[4], const float rate[3], float q_dot[4])
{
    const float p[4] = {0.0f, rate[0], rate[1], rate[2]};
    int i;
    quaternion_product(q, p, q_dot);
    for (i = 0; i < 4; ++i) {
        q_dot[i] *= 0.5f;
    }
}

/* Madgwick's MARG update (ahrs' Madgwick.updateMARG: gradient step on the objective (31) with Jacobian (32)). */
CLASSIC_LINKAGE void madgwick_update(classic_filter *filter, const float gyr[3], const float acc[3],
                                     const float mag[3], float dt)
{
    float *q = filter->q, q_dot[4], a[3], m[4], h[4], qm[4], q_conj[4], f[6], g[4], n;
    float bx, bz, w, x, y, z;
    int i, j;
    float a_norm = norm3(acc), m_norm = norm3(mag);
    if (norm3(gyr) == 0.0f || m_norm == 0.0f) {
        return;
    }
    quaternion_rate(q, gyr, q_dot);
    if (a_norm > 0.0f) {
        for (i = 0; i < 3; ++i) {
            a[i] = acc[i] / a_norm;
            m[i + 1] = mag[i] / m_norm;
        }
        m[0] = 0.0f;
        q_conj[0] = q[0];
        for (i = 1; i < 4; ++i) {
            q_conj[i] = -q[i];
        }
        quaternion_product(m, q_conj, qm);
        quaternion_product(q, qm, h); /* (45) */
        bx = sqrtf(h[1] * h[1] + h[2] * h[2]); /* (46) */
        bz = h[3];
        n = 1.0f / sqrtf(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        w = q[0] * n, x = q[1] * n, y = q[2] * n, z = q[3] * n;
        f[0] = 2.0f * (x * z - w * y) - a[0]; /* (31) */
        f[1] = 2.0f * (w * x + y * z) - a[1];
        f[2] = 2.0f * (0.5f - x * x - y * y) - a[2];
        f[3] = 2.0f * bx * (0.5f - y * y - z * z) + 2.0f * bz * (x * z - w * y) - m[1];
        f[4] = 2.0f * bx * (x * y - w * z) + 2.0f * bz * (w * x + y * z) - m[2];
        f[5] = 2.0f * bx * (w * y + x * z) + 2.0f * bz * (0.5f - x * x - y * y) - m[3];
        {
            const float J[6][4] = { /* (32) */
                {-2.0f * y, 2.0f * z, -2.0f * w, 2.0f * x},
                {2.0f * x, 2.0f * w, 2.0f * z, 2.0f * y},
                {0.0f, -4.0f * x, -4.0f * y, 0.0f},
                {-2.0f * bz * y, 2.0f * bz * z, -4.0f * bx * y - 2.0f * bz * w, -4.0f * bx * z + 2.0f * bz * x},
                {-2.0f * bx * z + 2.0f * bz * x, 2.0f * bx * y + 2.0f * bz * w, 2.0f * bx * x + 2.0f * bz * z,
                 -2.0f * bx * w + 2.0f * bz * y},
                {2.0f * bx * y, 2.0f * bx * z - 4.0f * bz * x, 2.0f * bx * w - 4.0f * bz * y, 2.0f * bx * x}};
            for (j = 0, n = 0.0f; j < 4; ++j) {
                for (i = 0, g[j] = 0.0f; i < 6; ++i) {
                    g[j] += J[i][j] * f[i]; /* (34) */
                }
                n += g[j] * g[j];
            }
        }
        if (n > 0.0f) {
            n = 1.0f / sqrtf(n);
            for (j = 0; j < 4; ++j) {
                q_dot[j] -= MADGWICK_BETA * g[j] * n; /* (33) */
            }
        }
    }
    quaternion_integrated(q, q_dot, dt); /* (13) */
}

/* Mahony's MARG update (ahrs' Mahony.updateMARG: the explicit complementary filter with its bias integral). */
CLASSIC_LINKAGE void mahony_update(classic_filter *filter, const float gyr[3], const float acc[3],
                                   const float mag[3], float dt)
{
    float *q = filter->q, a[3], m[3], R[3][3], h[3], v_a[3], v_m[3], b[3], e[3], rate[3], q_dot[4], n;
    float a_norm = norm3(acc), m_norm = norm3(mag);
    int i, j;
    if (norm3(gyr) == 0.0f) {
        return;
    }
    for (i = 0; i < 3; ++i) {
        rate[i] = gyr[i];
    }
    if (a_norm > 0.0f && m_norm > 0.0f) {
        const float w = q[0], x = q[1], y = q[2], z = q[3];
        R[0][0] = 1.0f - 2.0f * (y * y + z * z), R[0][1] = 2.0f * (x * y - w * z), R[0][2] = 2.0f * (x * z + w * y);
        R[1][0] = 2.0f * (x * y + w * z), R[1][1] = 1.0f - 2.0f * (x * x + z * z), R[1][2] = 2.0f * (y * z - w * x);
        R[2][0] = 2.0f * (x * z - w * y), R[2][1] = 2.0f * (w * x + y * z), R[2][2] = 1.0f - 2.0f * (x * x + y * y);
        for (i = 0; i < 3; ++i) {
            a[i] = acc[i] / a_norm;
            m[i] = mag[i] / m_norm;
        }
        for (i = 0; i < 3; ++i) {
            h[i] = R[i][0] * m[0] + R[i][1] * m[1] + R[i][2] * m[2]; /* the field in the earth frame */
        }
        b[0] = 0.0f, b[1] = sqrtf(h[0] * h[0] + h[1] * h[1]), b[2] = h[2];
        for (j = 0; j < 3; ++j) {
            v_a[j] = R[2][j]; /* R^T e_z: gravity expected in the body */
            v_m[j] = R[0][j] * b[0] + R[1][j] * b[1] + R[2][j] * b[2];
        }
        n = 1.0f / norm3(v_m);
        for (j = 0; j < 3; ++j) {
            v_m[j] *= n;
        }
        e[0] = a[1] * v_a[2] - a[2] * v_a[1] + m[1] * v_m[2] - m[2] * v_m[1]; /* (32c), (48a) */
        e[1] = a[2] * v_a[0] - a[0] * v_a[2] + m[2] * v_m[0] - m[0] * v_m[2];
        e[2] = a[0] * v_a[1] - a[1] * v_a[0] + m[0] * v_m[1] - m[1] * v_m[0];
        for (i = 0; i < 3; ++i) {
            filter->bias[i] += -MAHONY_KI * e[i] * dt; /* (32b), (48c) */
            rate[i] = rate[i] - filter->bias[i] + MAHONY_KP * e[i]; /* (48b) */
        }
    }
    quaternion_rate(q, rate, q_dot); /* (45) */
    quaternion_integrated(q, q_dot, dt);
}

#endif /* CLASSIC_DECLARATIONS */

#endif
