/*
 * Internal inline math of libtwr, shared by the scalar API (lfb.c, lqr.c, dynamics.c) and
 * the batch kernel (rollout.c) so that a batch equals a loop of single calls bit for bit.
 *
 * Everything here is branch-free arithmetic on twr_real (selections are ternaries that
 * compilers turn into blends) so that a loop over SIMD lanes calling it vectorises: no
 * libm call in the double build (sin/cos are the polynomial below), no integer division.
 * The operation order follows the Python reference (twr.plants.model, twr.controllers); the only
 * deviations are constant divisors replaced by precomputed reciprocals and one reciprocal
 * of the determinant, which move results by an ulp (tests/tolerances.py C_VS_PYTHON).
 */
#ifndef TWR_INTERNAL_H
#define TWR_INTERNAL_H

#include <float.h>
#include <math.h>

#include "twr/twr.h"

/* Math of twr_real: float functions in the float build, so that a single-precision FPU
 * never falls back to software double (the export's cross-compile checks this with
 * -Wdouble-promotion). */
#ifdef TWR_USE_FLOAT
#define TWR_REAL_MAX FLT_MAX
#define TWR_EPSILON FLT_EPSILON
#define TWR_R(x) x##f
#define TWR_FABS fabsf
#define TWR_SQRT sqrtf
#define TWR_ACOS acosf
#define TWR_COS cosf
#else
#define TWR_REAL_MAX DBL_MAX
#define TWR_EPSILON DBL_EPSILON
#define TWR_R(x) x
#define TWR_FABS fabs
#define TWR_SQRT sqrt
#define TWR_ACOS acos
#define TWR_COS cos
#endif

/* Forced inlining of the small math below: a kernel compiled for another instruction set
 * (target clones) must get its own copy to vectorise it. */
#if defined(__GNUC__)
#define TWR_INLINE static inline __attribute__((always_inline))
#else
#define TWR_INLINE static inline
#endif

/** 1 when v is finite (false for NaN and +-inf), without a libm call. */
TWR_INLINE int twr__finite(twr_real v) { return TWR_FABS(v) <= TWR_REAL_MAX; }

/* The sin/cos kernels below round to an integer by adding and subtracting 1.5 * 2^(p-1):
 * that needs arithmetic in the type's own precision (FLT_EVAL_METHOD 0, not x87), no
 * value-changing optimisation (-ffast-math would fold the pair away) and the default
 * round-to-nearest mode (not checkable here; the C tests check it at run time). */
#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0
#error "libtwr's sin/cos needs FLT_EVAL_METHOD == 0 (SSE2 or a single-precision FPU, not x87)"
#endif
#ifdef __FAST_MATH__
#error "libtwr must not be compiled with -ffast-math (its sin/cos rounding trick needs IEEE)"
#endif

#ifdef TWR_USE_FLOAT
/*
 * sin and cos of x (rad) in float, max abs error 1.2e-7 (one float ulp at 1; measured
 * 9.2e-8 for |x| < 1000 against double sin/cos, checked by the C tests), branch-free, for
 * |x| < 2^16 pi/2. Cody-Waite reduction by pi/2 in three parts (the leading parts have 8
 * and 12 bits, so fn pio2_1 and fn pio2_2 are exact; NaN and inf give NaN), then our own
 * polynomials on
 * [-pi/4, pi/4] (odd degree 7 for sin, even degree 8 for cos; coefficients fitted by
 * Lawson-weighted least squares, near minimax, to the absolute error, rounded to float).
 */
TWR_INLINE void twr__sincos(float x, float *s, float *c) {
    const float toint = 12582912.0f; /* 1.5 * 2^23: adding it rounds to integer */
    const float invpio2 = 0.636619772f;
    const float pio2_1 = 1.5703125f, pio2_2 = 4.837512970e-4f, pio2_3 = 7.549790126e-8f;
    const float S1 = -0.166666508f, S2 = 8.33197217e-3f, S3 = -1.94948283e-4f;
    const float C1 = 4.16666456e-2f, C2 = -1.38873607e-3f, C3 = 2.44375915e-5f;
    float fn = (x * invpio2 + toint) - toint; /* nearest integer to x / (pi/2) */
    int n = (int)fn;                          /* quadrant; n & 3 is n mod 4, also for n < 0 */
    float r = ((x - fn * pio2_1) - fn * pio2_2) - fn * pio2_3; /* |r| <= pi/4 */
    float z = r * r;
    float sr = r + r * z * (S1 + z * (S2 + z * S3));
    float cr = (1.0f - 0.5f * z) + z * z * (C1 + z * (C2 + z * C3));
    float sb = (n & 1) ? cr : sr, cb = (n & 1) ? sr : cr;
    *s = (n & 2) ? -sb : sb;
    *c = ((n + 1) & 2) ? -cb : cb;
}
#else
/* The reduction and the kernels of twr__sincos: returns fn, the nearest integer to
 * x / (pi/2), with sin r and cos r of r = x - fn pi/2 in *sr and *cr. */
TWR_INLINE double twr__sincos_reduced(double x, double *sr, double *cr) {
    const double toint = 6755399441055744.0; /* 1.5 * 2^52: adding it rounds to integer */
    const double invpio2 = 6.36619772367581382433e-01;
    const double pio2_1 = 1.57079632673412561417e+00;
    const double pio2_1t = 6.07710050650619224932e-11;
    const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                 S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                 S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
    const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                 C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                 C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
    double fn = (x * invpio2 + toint) - toint;  /* nearest integer to x / (pi/2) */
    double r = (x - fn * pio2_1) - fn * pio2_1t; /* x - fn pi/2, |r| <= pi/4 */
    double z = r * r, w = z * z;
    double rs = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    double rc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    double hz = 0.5 * z, one_hz = 1.0 - hz;
    *sr = r + z * r * (S1 + z * rs);
    *cr = one_hz + (((1.0 - one_hz) - hz) + z * rc);
    return fn;
}

/*
 * sin and cos of x (rad), within about one ulp for |x| < 2^20 pi/2, branch-free.
 * Cody-Waite reduction by pi/2 in two parts (the leading part has 33 bits, so n pio2_1 is
 * exact for |n| < 2^20), then the minimax kernels of fdlibm/musl (__sin, __cos) on
 * [-pi/4, pi/4] and a selection by quadrant. Beyond 2^20 pi/2 the reduction loses
 * accuracy gradually; NaN and +-inf give NaN.
 */
TWR_INLINE void twr__sincos(double x, double *s, double *c) {
    const double toint = 6755399441055744.0; /* 1.5 * 2^52: adding it rounds to integer */
    double sr, cr, fn = twr__sincos_reduced(x, &sr, &cr);
    double q = fn - 4.0 * ((fn * 0.25 + toint) - toint); /* fn mod 4 in {-2, -1, 0, 1, 2} */
    int odd = (q == 1.0) | (q == -1.0);
    int neg_s = (q == 2.0) | (q == -2.0) | (q == -1.0);
    int neg_c = (q == 1.0) | (q == 2.0) | (q == -2.0);
    double sb = odd ? cr : sr, cb = odd ? sr : cr;
    *s = neg_s ? -sb : sb;
    *c = neg_c ? -cb : cb;
}
#endif

/** Wheel and pitch accelerations (m/s^2, rad/s^2) by Cramer's rule, given s = sin(theta),
 *  c = cos(theta), the pitch rate (rad/s) and the torque (N m): eqs. 1-2 when reaction is 0,
 *  the reaction plant (the body's equation gains -T, eq. 1r) when it is 1. */
static inline void twr__accel(const twr_params *p, int reaction, twr_real s, twr_real c,
                              twr_real thetadot, twr_real torque, twr_real *xddot,
                              twr_real *thetaddot) {
    twr_real a11 = p->Ml * c, a12 = p->Ml2_Ip, a21 = p->a21, a22 = p->Mlr * c;
    twr_real b1 = reaction ? p->Mgl * s - torque : p->Mgl * s;
    twr_real b2 = torque + p->Mlr * s * thetadot * thetadot;
    twr_real inv_det = TWR_R(1.0) / (a11 * a22 - a12 * a21);
    *xddot = (b1 * a22 - a12 * b2) * inv_det;
    *thetaddot = (a11 * b2 - a21 * b1) * inv_det;
}

/** The folded constants of an LFB law (twr_lfb_init() stores them in the controller). */
typedef twr_lfb_folded twr__lfb_k;

/** V1 of the LFB law (twr_lfb_v1) at a physical state, given cs = cos(theta). */
static inline twr_real twr__lfb_v1_sc(const twr_lfb *c, const twr_real state[4],
                                      twr_real speed_ref, twr_real cs) {
    const twr__lfb_k *k = &c->folded;
    twr_real w, v0;
    twr_real qp = state[TWR_XDOT] * k->inv_speed, thp = state[TWR_THETADOT] * k->time_scale;
    twr_real dq = qp - speed_ref * k->inv_speed;
    twr_real wp, wc;
    v0 = TWR_R(0.5) * (k->k1 * cs * cs - TWR_R(1.0)) * thp * thp + (TWR_R(1.0) - cs) * k->inv1a;
    /* both forms, then a selection: no branch, so that a lane loop vectorises */
    wp = (dq + k->k1 * thp * cs) * k->inv1a;
    wc = dq * k->inv1a + k->k1 * thp * cs;
    w = k->printed ? wp : wc;
    return k->printed ? k->kd * v0 + TWR_R(0.5) * w * w
                      : k->kd * v0 + TWR_R(0.5) * c->gains.kw * w * w;
}

/* z' P z of the linear law (NaN without its cost matrix), z as twr__lqr_eval forms it:
 * sum_i z_i (sum_j P_ij z_j). */
static inline twr_real twr__lqr_cost(const twr_controller *c, const twr_real state[4],
                                     twr_real speed_ref) {
    twr_real z[4], v = 0;
    int i, j, n = c->lqr.include_position ? 4 : 3, o = n - 3;
    if (!c->lqr_has_cost) return (twr_real)NAN;
    if (o) z[0] = state[TWR_X];
    z[o] = state[TWR_XDOT] - speed_ref;
    z[o + 1] = state[TWR_THETA];
    z[o + 2] = state[TWR_THETADOT];
    for (i = 0; i < n; i++) {
        twr_real row = 0;
        for (j = 0; j < n; j++) row += c->lqr_cost[i * n + j] * z[j];
        v += z[i] * row;
    }
    return v;
}

/** The rollouts' V of a wrapped law (twr_controller_lyapunov) given sin and cos of the
 *  state's pitch (controller.c). */
twr_real twr__controller_v_sc(const twr_controller *c, const twr_real state[4],
                              twr_real speed_ref, twr_real s, twr_real cs);

/* The time derivative of a plant's state (twr_dynamics, twr_reaction_dynamics). */
typedef void (*twr__plant_fn)(const twr_params *p, const twr_real state[4], twr_real torque,
                              twr_real dstate[4]);

/* One classical RK4 step of the plant `dynamics` with the torque held (dynamics.c): the
 * single-step function of every plant. */
void twr__rk4_step(twr__plant_fn dynamics, const twr_params *p, const twr_real state[4],
                   twr_real torque, twr_real dt, twr_real out[4]);

static inline twr__lfb_k twr__lfb_constants(const twr_params *p, const twr_lfb_gains *g,
                                            twr_lfb_variant variant, twr_real guard) {
    twr__lfb_k k;
    k.inv_speed = TWR_R(1.0) / p->speed_scale;
    k.time_scale = p->time_scale;
    k.inv1a = TWR_R(1.0) / (TWR_R(1.0) + p->a);
    k.k1 = g->k1;
    k.kd = g->kd;
    k.printed = variant == TWR_LFB_PRINTED;
    k.kv = k.printed ? TWR_R(1.0) : g->kv;
    k.kw_eff = k.printed ? k.inv1a : g->kw;
    k.torque_scale = p->torque_scale;
    k.one_db = TWR_R(1.0) + p->delta + p->b;
    k.guard = guard;
    /* the folded form: kv Z = z_dq dq + z_thc theta' cos theta, W = dq/(1+a) + cw2 th' c */
    k.z_dq = k.kv * (k.kw_eff * k.inv1a);
    k.z_thc = k.kv * (k.kd + k.kw_eff * (k.printed ? k.k1 * k.inv1a : k.k1));
    k.p_tq = k.one_db * k.torque_scale / k.inv1a;
    return k;
}

/* Placeholder constants for a lane kernel that runs another law (never evaluated). */
static inline twr__lfb_k twr__lfb_constants_zero(void) {
    twr__lfb_k k = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    return k;
}

#ifdef TWR_USE_FLOAT
/*
 * The LFB law at one physical state, microcontroller form (float build): the folded
 * constants of twr_lfb_init() and one division, torque = (c^2 torque_scale - p_tq) num /
 * gamma' + beta torque_scale with gamma' = 1 - k1 c^2, num = kv Z + k1 beta; algebraically
 * the law of the double build below. Returns the torque (N m) and writes the status as a
 * twr_real (a twr_ctrl_status).
 */
static inline twr_real twr__lfb_eval(const twr__lfb_k *k, twr_real xdot, twr_real theta,
                                     twr_real thetadot, twr_real x, twr_real s, twr_real c,
                                     twr_real qp_ref, twr_real *status) {
    twr_real thp = thetadot * k->time_scale, dq = xdot * k->inv_speed - qp_ref, c2 = c * c;
    twr_real gamma = TWR_R(1.0) - k->k1 * c2;
    twr_real beta = s * (c * k->inv1a - thp * thp);
    twr_real num = k->z_dq * dq + k->z_thc * (thp * c) + k->k1 * beta; /* -(v gamma') */
    int singular = TWR_FABS(gamma) < k->guard;
    /* gamma, or about 1 when singular (no division by zero), without a branch */
    twr_real g = gamma + (twr_real)singular * (TWR_R(1.0) - gamma);
    twr_real torque = (c2 * k->torque_scale - k->p_tq) * num / g + beta * k->torque_scale;
    /* x 0 is 0 for finite values, NaN otherwise: one test for the state and the torque */
    int bad = !(xdot * TWR_R(0.0) + theta * TWR_R(0.0) + thetadot * TWR_R(0.0) + x * TWR_R(0.0) +
                    torque * TWR_R(0.0) ==
                TWR_R(0.0));
    *status = bad ? (twr_real)TWR_CTRL_NONFINITE
                  : (singular ? (twr_real)TWR_CTRL_SINGULAR : (twr_real)TWR_CTRL_OK);
    return (bad | singular) ? TWR_R(0.0) : torque;
}
#else
/*
 * The LFB law at one physical state: returns the torque (N m) and writes the status as a
 * twr_real (a twr_ctrl_status) so that lanes of a batch stay in one type.
 * qp_ref is the normalised speed reference; s, c are sin and cos of theta.
 */
static inline twr_real twr__lfb_eval(const twr__lfb_k *k, twr_real xdot, twr_real theta,
                                     twr_real thetadot, twr_real x, twr_real s, twr_real c,
                                     twr_real qp_ref, twr_real *status) {
    twr_real qp = xdot * k->inv_speed;
    twr_real thp = thetadot * k->time_scale;
    twr_real one_k1c2 = TWR_R(1.0) - k->k1 * c * c;
    twr_real dq = qp - qp_ref;
    twr_real wc = (dq + k->k1 * thp * c) * k->inv1a;       /* printed W */
    twr_real wr = dq * k->inv1a + k->k1 * thp * c;         /* corrected W */
    twr_real w = k->printed ? wc : wr;
    twr_real zz = k->kd * thp * c + k->kw_eff * w;
    twr_real thp2 = thp * thp;
    twr_real beta = s * (c * k->inv1a - thp2);
    twr_real gamma = one_k1c2 * k->inv1a;
    int singular = TWR_FABS(one_k1c2) < k->guard;
    /* no division by a zero gamma (undefined in ISO C): the torque is replaced anyway */
    twr_real v = -(k->kv * zz + k->k1 * beta) / (singular ? TWR_R(1.0) : gamma);
    twr_real u = (k->one_db - c * c * k->inv1a) * v + s * c * k->inv1a - thp2 * s;
    twr_real torque = u * k->torque_scale;
    int bad = !(twr__finite(xdot) & twr__finite(theta) & twr__finite(thetadot) &
                twr__finite(x));
    torque = singular ? TWR_R(0.0) : torque;
    bad = bad | !twr__finite(torque);
    *status = bad ? (twr_real)TWR_CTRL_NONFINITE
                  : (singular ? (twr_real)TWR_CTRL_SINGULAR : (twr_real)TWR_CTRL_OK);
    return bad ? TWR_R(0.0) : torque;
}
#endif

/* The linear law T = -K z at one physical state, status as in twr__lfb_eval. */
static inline twr_real twr__lqr_eval(const twr_lqr *c, twr_real x, twr_real xdot,
                                     twr_real theta, twr_real thetadot, twr_real speed_ref,
                                     twr_real *status) {
    twr_real dv = xdot - speed_ref;
    twr_real torque;
    int bad;
    if (c->include_position) {
        torque = -(((x * c->K[0] + dv * c->K[1]) + theta * c->K[2]) + thetadot * c->K[3]);
    } else {
        torque = -((dv * c->K[0] + theta * c->K[1]) + thetadot * c->K[2]);
    }
    bad = !(twr__finite(xdot) & twr__finite(theta) & twr__finite(thetadot) & twr__finite(x) &
            twr__finite(torque));
    *status = bad ? (twr_real)TWR_CTRL_NONFINITE : (twr_real)TWR_CTRL_OK;
    return bad ? TWR_R(0.0) : torque;
}

/* np.clip semantics: NaN passes through; returns the clipped torque, sets *sat. */
static inline twr_real twr__saturate(twr_real torque, twr_real limit, twr_real *sat) {
    int on = limit > TWR_R(0.0);
    *sat = (on & (TWR_FABS(torque) > limit)) ? TWR_R(1.0) : TWR_R(0.0);
    torque = (on & (torque > limit)) ? limit : torque;
    return (on & (torque < -limit)) ? -limit : torque;
}

#endif /* TWR_INTERNAL_H */
