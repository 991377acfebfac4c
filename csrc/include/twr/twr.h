/**
 * @file twr.h
 * @brief libtwr: the LFB and LQR laws, the plant of eqs. 1-2 and batch rollouts of a
 *        two-wheeled self-balancing robot (wheeled inverted pendulum), in C99.
 *
 * The Python package `twr` is the oracle: every function here mirrors one of it and is
 * tested against vectors that Python writes (tests/vectors/).
 *
 * Conventions
 * - Precision: one typedef, ::twr_real, double by default, float when the library is
 *   compiled with `-DTWR_USE_FLOAT` (microcontrollers with a single-precision FPU).
 * - State layout (physical, SI): index ::TWR_X wheel travel x (m, + forward), ::TWR_XDOT
 *   wheel speed (m/s), ::TWR_THETA pitch from the upright (rad, + leaning forward),
 *   ::TWR_THETADOT pitch rate (rad/s). Torque T is the total of both wheels, N m.
 * - Every struct is owned by the caller; `*_init` validates and fills it, the other
 *   functions only read it. Nothing allocates, prints, exits or keeps global state.
 * - Control laws return a ::twr_ctrl_status and always write a finite torque (0 when the
 *   status is not ::TWR_CTRL_OK).
 * - The core files (everything but twr_rollout_parallel()) use no threads, so the library
 *   also builds for WebAssembly and bare-metal targets.
 * - Beside this header: twr/twr_reaction.h (the reaction plant and its law) and
 *   twr/twr_sensed.h (the sampled loop with the hardware: noise and delay, instruments,
 *   the complementary and Kalman filters, DC motors; twr_rollout_sensed()).
 */
#ifndef TWR_TWR_H
#define TWR_TWR_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#ifdef TWR_USE_FLOAT
/** Real type of the library: float in this build. */
typedef float twr_real;
#else
/** Real type of the library: double in this build. */
typedef double twr_real;
#endif

/** Version of the library (matches the Python package). */
#define TWR_VERSION "0.1.0"

/* cffi-begin (the declarations below are read by the Python binding) */

/** Index of each state component (layout of twr.plants.model). */
enum twr_state_index {
    TWR_X = 0,        /**< wheel travel x, m */
    TWR_XDOT = 1,     /**< wheel speed, m/s */
    TWR_THETA = 2,    /**< pitch from the upright, rad */
    TWR_THETADOT = 3, /**< pitch rate, rad/s */
    TWR_STATE_SIZE = 4
};

/** Status of one evaluation of a control law (= Python `ControlStatus`). */
typedef enum twr_ctrl_status {
    TWR_CTRL_OK = 0,        /**< torque valid */
    TWR_CTRL_SINGULAR = 1,  /**< LFB within its guard of |theta| = theta_tilde; torque 0 */
    TWR_CTRL_NONFINITE = 2  /**< NaN/inf in the state or the torque; torque 0 */
} twr_ctrl_status;

/** How a rollout member ended (= Python `SimStatus`). */
typedef enum twr_sim_status {
    TWR_SIM_COMPLETED = 0, /**< reached the horizon */
    TWR_SIM_FELL = 1,      /**< |theta| reached the fall angle */
    TWR_SIM_SINGULAR = 2,  /**< the control law reported its singularity */
    TWR_SIM_NONFINITE = 3, /**< state or torque became NaN or infinite */
    TWR_SIM_NUMERICAL = 4  /**< the integration was unstable at this step (set by the caller's
                                check of the linearised loop against RK4's region; not a fall) */
} twr_sim_status;

/** Error codes of the init and rollout functions (0 is success, errors are negative). */
typedef enum twr_error {
    TWR_OK = 0,
    TWR_ERR_NULL = -1,       /**< a required pointer was NULL */
    TWR_ERR_PARAM = -2,      /**< a robot parameter is not finite or out of its range */
    TWR_ERR_GAIN = -3,       /**< a gain is not finite or out of its range */
    TWR_ERR_GUARD = -4,      /**< the singular guard is not in (0, k1 - 1) */
    TWR_ERR_VARIANT = -5,    /**< unknown LFB variant or controller kind */
    TWR_ERR_CONFIG = -6,     /**< a rollout setting is out of range */
    TWR_ERR_THREADS = -7     /**< threads could not be started */
} twr_error;

/** Which reading of eqs. 13-16 the LFB law uses (see docs/errata.md). */
typedef enum twr_lfb_variant {
    TWR_LFB_CORRECTED = 0, /**< W = (q'-q'_ref)/(1+a) + k1 th' cos th, dV1/dtau = -kv Z^2 */
    TWR_LFB_PRINTED = 1    /**< the law as printed (kv, kw unused), kept for comparison */
} twr_lfb_variant;

/** Kind of controller held by a ::twr_controller. */
typedef enum twr_controller_kind {
    TWR_CONTROLLER_LFB = 0,         /**< the paper's LFB law (::twr_lfb) */
    TWR_CONTROLLER_LQR = 1,         /**< linear state feedback (::twr_lqr) */
    TWR_CONTROLLER_LFB_REACTION = 2 /**< the reaction plant's LFB law (::twr_lfb_reaction) */
} twr_controller_kind;

/** Which plant a rollout integrates (= Python `twr.plants.PLANTS`). */
typedef enum twr_plant_kind {
    TWR_PLANT_PAPER = 0,   /**< eqs. 1-2 as printed: the body does not feel the wheel torque */
    TWR_PLANT_REACTION = 1 /**< the motor between body and wheels: the body feels -T
                                (docs/reaction-plant.md, twr/twr_reaction.h) */
} twr_plant_kind;

/** Robot parameters (SI) and the derived groups of the normalisation. Fill with
 *  twr_params_init(); the derived members are computed there, never set by hand. */
typedef struct twr_params {
    twr_real M;  /**< body mass, kg */
    twr_real m;  /**< mass of both wheels, kg */
    twr_real I;  /**< inertia of both wheels about the axle, kg m^2 */
    twr_real Ip; /**< body inertia about its centre of mass, kg m^2 */
    twr_real l;  /**< centre-of-mass height above the axle, m */
    twr_real r;  /**< wheel radius, m */
    twr_real g;  /**< gravitational acceleration, m/s^2 */
    /* derived */
    twr_real a;            /**< Ip / (M l^2), 1 */
    twr_real delta;        /**< m / M, 1 */
    twr_real b;            /**< I / (M r^2), 1 */
    twr_real time_scale;   /**< sqrt(l/g), s per unit of normalised time */
    twr_real speed_scale;  /**< sqrt(g l), m/s per unit of q' */
    twr_real torque_scale; /**< M g r, N m per unit of u */
    /* products of eqs. 1-2 in the operation order of twr.plants.model.accelerations */
    twr_real Ml;     /**< M l, kg m */
    twr_real Ml2_Ip; /**< M l l + Ip, kg m^2 */
    twr_real a21;    /**< r (M + m) + I / r, kg m */
    twr_real Mlr;    /**< M l r, kg m^2 */
    twr_real Mgl;    /**< M g l, N m */
} twr_params;

/** Gains of the LFB law (dimensionless). */
typedef struct twr_lfb_gains {
    twr_real k1; /**< shape of V0, > 1; theta_tilde = arccos(1/sqrt(k1)) */
    twr_real kd; /**< weight of V0 in V1, > 0 */
    twr_real kv; /**< damping gain, > 0 */
    twr_real kw; /**< weight of W^2 in V1, > 0 */
} twr_lfb_gains;

/** Constants of the LFB law folded once by twr_lfb_init(), so that one call of the law
 *  divides only once (by gamma); never set by hand. */
typedef struct twr_lfb_folded {
    twr_real inv_speed;    /**< 1 / speed_scale, s/m */
    twr_real time_scale;   /**< sqrt(l/g), s */
    twr_real inv1a;        /**< 1 / (1 + a), 1 */
    twr_real k1;           /**< k1, 1 */
    twr_real kd;           /**< kd, 1 */
    twr_real kv;           /**< kv (1 in the printed variant), 1 */
    twr_real kw_eff;       /**< kw (1 / (1 + a) in the printed variant), 1 */
    twr_real torque_scale; /**< M g r, N m */
    twr_real one_db;       /**< 1 + delta + b, 1 */
    twr_real guard;        /**< the singular guard, 1 */
    int printed;           /**< 1 for ::TWR_LFB_PRINTED */
    twr_real z_dq;         /**< kv Z = z_dq (q' - q'_ref) + z_thc theta' cos theta, 1 */
    twr_real z_thc;        /**< see z_dq, 1 */
    twr_real p_tq;         /**< (1 + delta + b)(1 + a) M g r, N m */
} twr_lfb_folded;

/** An LFB controller: the design robot, gains, variant, guard and derived constants.
 *  Fill with twr_lfb_init(). */
typedef struct twr_lfb {
    twr_params params;           /**< robot the law is designed for */
    twr_lfb_gains gains;         /**< gains */
    twr_lfb_variant variant;     /**< reading of eqs. 13-16 */
    twr_real singular_guard;     /**< SINGULAR where |1 - k1 cos^2 theta| < guard, 1 */
    twr_real theta_tilde;        /**< arccos(1/sqrt(k1)), rad */
    twr_real certified_tilt;     /**< arccos(sqrt((1 + guard)/k1)): the law acts inside, rad */
    twr_real omega1_level;       /**< K of Omega_1 = kd (1 - cos certified_tilt)/(1+a), 1 */
    twr_lfb_folded folded;       /**< constants of the law folded at init */
} twr_lfb;

/** Linear state feedback T = -K z, z = (xdot - xdot_ref, theta, thetadot) or, with
 *  position, z = (x, xdot - xdot_ref, theta, thetadot). Fill with twr_lqr_init(). */
typedef struct twr_lqr {
    twr_real K[4];        /**< gains on z: N m per m, per m/s, per rad, per rad/s */
    int include_position; /**< 1 when z includes x (then use a zero speed reference) */
} twr_lqr;

/** The LFB law of the reaction plant: the design robot, gains, guard and derived constants.
 *  Fill with twr_lfb_reaction_init() (twr/twr_reaction.h). */
typedef struct twr_lfb_reaction {
    twr_params params;       /**< robot the law is designed for */
    twr_lfb_gains gains;     /**< gains (k1 > 1) */
    twr_real singular_guard; /**< SINGULAR where |P(theta)| < guard, 1 */
    twr_real rho;            /**< r / l, 1 */
    twr_real certified_tilt; /**< min(tilt where P = guard, pi/2): the law acts inside, rad */
    twr_real omega1_level;   /**< K of Omega_1 = kd (1 - cos certified_tilt)/(1+a), 1 */
    /* folded by twr_lfb_reaction_init() for the float build's one-division law */
    twr_real inv_speed; /**< 1 / speed_scale, s/m */
    twr_real inv1a;     /**< 1 / (1 + a), 1 */
    twr_real e;         /**< 1 + delta + b, 1 */
    twr_real re;        /**< rho e, 1 */
} twr_lfb_reaction;

/** A controller of any kind, for the rollout. Fill with twr_controller_lfb(),
 *  twr_controller_lqr() or twr_controller_lfb_reaction(). */
typedef struct twr_controller {
    twr_controller_kind kind; /**< which of the laws */
    twr_lfb lfb;
    twr_lqr lqr;
    twr_lfb_reaction lfb_reaction;
    /** The LQR's cost-to-go matrix P of V = z' P z (row-major, n x n with n the length of
     *  z: 3, or 4 with position), set by twr_controller_lqr_cost(); the rollouts' V
     *  metrics of an LQR are NaN without it (lqr_has_cost 0, a zeroed struct) */
    twr_real lqr_cost[16];
    int lqr_has_cost; /**< 1 once lqr_cost holds P */
} twr_controller;

/** Settings of a rollout (mirror the keywords of twr.simulate.simulate). */
typedef struct twr_rollout_config {
    twr_real dt;           /**< RK4 step, s, > 0 */
    long n_steps;          /**< number of RK4 steps (horizon = n_steps dt), >= 1 */
    twr_real speed_ref;    /**< speed reference, m/s, finite */
    twr_real torque_limit; /**< |T| <= torque_limit, N m; 0 means no limit */
    long hold_steps;       /**< sampled control: hold the torque this many steps; 0 =
                                continuous (the law evaluated at every RK4 stage) */
    long record_every;     /**< keep every record_every-th step in the output, >= 1 */
    twr_real fall_angle;   /**< |theta| at which a member has fallen, rad, > 0 */
    twr_plant_kind plant;  /**< the plant integrated (0, the default of a zeroed struct: the
                                paper's) */
} twr_rollout_config;

/** Metrics accumulated at every RK4 step of a rollout member, whatever is recorded
 *  (= twr.sim.stepmetrics.FIELDS, in this order): trapezoids over the step grid up to the
 *  member's end, peaks, and 2 % settling times (NaN when the last state is outside the band;
 *  the band is 2 % of the initial error, or of the largest one when the signal starts on its
 *  target). Index of each in a member's row of twr_rollout_output.metrics. */
typedef enum twr_metric {
    TWR_METRIC_ISE_PITCH = 0,       /**< integral of theta^2 dt, rad^2 s */
    TWR_METRIC_ISE_SPEED_ERROR = 1, /**< integral of (xdot - xdot_ref)^2 dt, m^2/s */
    TWR_METRIC_TORQUE_ENERGY = 2,   /**< integral of T^2 dt over the steps a torque was applied */
    TWR_METRIC_PEAK_PITCH = 3,      /**< max |theta|, rad */
    TWR_METRIC_PEAK_SPEED = 4,      /**< max |xdot|, m/s */
    TWR_METRIC_PEAK_SPEED_ERROR = 5, /**< max |xdot - xdot_ref|, m/s */
    TWR_METRIC_PEAK_TORQUE = 6,     /**< max |T|, N m (NaN if no torque was applied) */
    TWR_METRIC_PITCH_PAST = 7,      /**< max of -sign(theta(0)) theta, >= 0, rad */
    TWR_METRIC_SETTLING_PITCH = 8,  /**< 2 % settling time of theta to 0, s */
    TWR_METRIC_SETTLING_SPEED = 9,  /**< 2 % settling time of xdot to xdot_ref, s */
    TWR_METRIC_SPAN = 10,           /**< time of the last state counted (the end), s */
    TWR_METRIC_LYAPUNOV_MAX_RATIO = 11, /**< max V / V(0) of the controller's V (NaN where V
                                             is undefined: an LQR without its cost matrix, or
                                             V(0) <= 0), 1 */
    TWR_METRIC_LYAPUNOV_MAX_RISE = 12,  /**< largest V(t_k+1) - V(t_k), 1 (NaN if V never
                                             had two finite values; negative: never rose) */
    TWR_METRIC_PEAK_FRICTION = 13,  /**< max |F_t| / F_n of the no-slip contact (inf once
                                         F_n <= 0), over the steps a torque was applied, 1 */
    TWR_METRIC_MIN_NORMAL = 14,     /**< min F_n, N, over the same steps */
    TWR_METRIC_LIFTOFF = 15,        /**< time of the first step with F_n <= 0, s (NaN: none) */
    TWR_METRIC_SETTLING_SPEED_ABS = 16, /**< settling time of xdot into the absolute band
                                             |xdot - xdot_ref| <= TWR_SPEED_BAND, s */
    TWR_METRIC_TORQUE_VARIATION = 17,   /**< sum of |T_k+1 - T_k| over the steps a torque
                                             was applied, N m */
    TWR_METRIC_STIFF_STEPS = 18,    /**< RK4 steps whose own stages put rho dt above
                                         TWR_STIFF_LIMIT (not a field of twr.sim.stepmetrics:
                                         the count behind ::TWR_SIM_NUMERICAL), 1 */
    TWR_N_METRICS = 19              /**< number of metrics per member */
} twr_metric;

/** Half-width of the speed's absolute settling band, m/s (= stepmetrics.SPEED_BAND_M_S). */
#define TWR_SPEED_BAND 0.02
/** rho dt above which an RK4 step no longer follows the mode it integrates, with rho =
 *  |k3 - k2| / (dt/2 |k2 - k1|) from the step's own stages (= numerics.STIFF_LIMIT). */
#define TWR_STIFF_LIMIT 2.0
/** Stiff steps after which a member's fall or non-finite state is numerical, not physical:
 *  with metrics, such a member ends as ::TWR_SIM_NUMERICAL (= numerics.STIFF_STEPS). */
#define TWR_STIFF_STEPS 10

/** Slots of a member's row of twr_rollout_output.metrics_carry: the accumulators' state
 *  (their partial sums, last points, first errors, start sign and the steps run), read and
 *  written by the library only. */
enum { TWR_N_CARRY = 41 };

/** Caller-owned output arrays of a rollout; any pointer may be NULL. n_rec is
 *  twr_rollout_n_records(). Samples after a member's end are NaN (saturated 0). */
typedef struct twr_rollout_output {
    twr_real *states;         /**< [n][n_rec][4] physical states at the samples */
    twr_real *torques;        /**< [n][n_rec] torque applied from each sample on, N m */
    unsigned char *saturated; /**< [n][n_rec] 1 where the torque limit was active */
    int *status;              /**< [n] ::twr_sim_status of each member */
    long *end_step;           /**< [n] step of each member's end (end time = end_step dt) */
    twr_real *final_state;    /**< [n][4] state at each member's end */
    twr_real *metrics;        /**< [n][TWR_N_METRICS] metrics accumulated at every step
                                   (::twr_metric) by the exact kernels (twr_rollout_fast()
                                   hands a call with them to twr_rollout()); NULL skips the
                                   accumulation (and the stiffness count behind
                                   ::TWR_SIM_NUMERICAL) */
    twr_real *metrics_carry;  /**< NULL, or [n][TWR_N_CARRY] the accumulators in and out (with
                                   metrics): a row of zeros starts the member afresh, a row a
                                   previous call wrote continues it, that call's run going on
                                   from its final state (a chunk of a longer run: the metrics
                                   equal one call's); every member's row is written at its
                                   end */
} twr_rollout_output;

/** Precision of this build.
 *  @return 64 for the double build, 32 for the float build (bits of ::twr_real). */
int twr_precision_bits(void);

/** Message of an error code. @param code a ::twr_error. @return static text, never NULL. */
const char *twr_error_message(int code);

/** Message of a control status. @param status a ::twr_ctrl_status. @return static text. */
const char *twr_ctrl_status_message(int status);

/** Message of a rollout status. @param status a ::twr_sim_status. @return static text. */
const char *twr_sim_status_message(int status);

/** Validate robot parameters and compute the derived groups (ranges of
 *  twr.params.RobotParams: each value finite in (0, high]).
 *  @param p   output, caller-owned
 *  @param M   body mass, kg, (0, 1e4]
 *  @param m   mass of both wheels, kg, (0, 1e4]
 *  @param I   inertia of both wheels about the axle, kg m^2, (0, 1e3]
 *  @param Ip  body inertia about its centre of mass, kg m^2, (0, 1e4]
 *  @param l   centre-of-mass height above the axle, m, (0, 100]
 *  @param r   wheel radius, m, (0, 10]
 *  @param g   gravitational acceleration, m/s^2, (0, 100]
 *  @return ::TWR_OK, ::TWR_ERR_NULL or ::TWR_ERR_PARAM (p is then left unchanged). */
int twr_params_init(twr_params *p, twr_real M, twr_real m, twr_real I, twr_real Ip,
                    twr_real l, twr_real r, twr_real g);

/** Physical state to normalised state (q, q', theta, theta'): q = x/l, q' = xdot/sqrt(g l),
 *  theta' = thetadot sqrt(l/g).
 *  @param p robot  @param state physical state (m, m/s, rad, rad/s)
 *  @param nstate output, normalised state (1, 1, rad, 1). */
void twr_to_normalised_state(const twr_params *p, const twr_real state[4], twr_real nstate[4]);

/** Inverse of twr_to_normalised_state().
 *  @param p robot @param nstate normalised state @param state output, physical state (SI). */
void twr_to_physical_state(const twr_params *p, const twr_real nstate[4], twr_real state[4]);

/** Normalised input u that makes q'' = v (eq. 5 with q'' replaced by v).
 *  @param p robot @param theta pitch, rad @param thetap theta' (1) @param v q'' (1)
 *  @return u = T/(M g r), 1. */
twr_real twr_pfl_input(const twr_params *p, twr_real theta, twr_real thetap, twr_real v);

/** Set up an LFB controller.
 *  @param c output, caller-owned
 *  @param p robot the law is designed for (from twr_params_init())
 *  @param gains k1 > 1, kd, kv, kw > 0 (finite)
 *  @param variant a ::twr_lfb_variant
 *  @param singular_guard in (0, k1 - 1), 1 (the Python default is 1e-3)
 *  @return ::TWR_OK or a negative ::twr_error (c is then left unchanged). */
int twr_lfb_init(twr_lfb *c, const twr_params *p, const twr_lfb_gains *gains,
                 twr_lfb_variant variant, twr_real singular_guard);

/** theta_tilde = arccos(1/sqrt(k1)), rad (NaN unless k1 > 1). @param k1 gain k1, 1. */
twr_real twr_lfb_theta_tilde(twr_real k1);

/** The LFB law: torque for a physical state.
 *  @param c controller from twr_lfb_init()
 *  @param state physical state (m, m/s, rad, rad/s)
 *  @param speed_ref speed reference, m/s
 *  @param torque output, total wheel torque, N m; 0 unless the status is ::TWR_CTRL_OK
 *  @return ::TWR_CTRL_OK, ::TWR_CTRL_SINGULAR (|1 - k1 cos^2 theta| < guard) or
 *          ::TWR_CTRL_NONFINITE (NaN/inf in the state or in the computed torque). */
twr_ctrl_status twr_lfb_control(const twr_lfb *c, const twr_real state[4], twr_real speed_ref,
                                twr_real *torque);

/** The normalised acceleration command v = -(kv Z + k1 beta)/gamma of eq. 16, without
 *  guard (it overflows at |theta| = theta_tilde).
 *  @param c controller @param nstate normalised state (q, q', theta, theta')
 *  @param qp_ref normalised speed reference q'_ref @return v, 1. */
twr_real twr_lfb_v(const twr_lfb *c, const twr_real nstate[4], twr_real qp_ref);

/** V1 = kd V0 + kw W^2 / 2 at a physical state (printed variant: kd V0 + W^2/2).
 *  @param c controller @param state physical state (SI) @param speed_ref m/s
 *  @return V1, 1 (NaN for a non-finite state). */
twr_real twr_lfb_v1(const twr_lfb *c, const twr_real state[4], twr_real speed_ref);

/** The Omega_1 monitor: is this state still certified to converge?
 *  @param c controller @param state physical state (SI) @param speed_ref m/s
 *  @return 1 when |theta| < certified_tilt and V1 < omega1_level (corrected constants),
 *          0 otherwise (also for a non-finite state). */
int twr_lfb_in_region(const twr_lfb *c, const twr_real state[4], twr_real speed_ref);

/** Set up a linear state feedback.
 *  @param c output @param K 3 gains (or 4 with position): N m per (m,) m/s, rad, rad/s
 *  @param include_position 0 or 1
 *  @return ::TWR_OK, ::TWR_ERR_NULL or ::TWR_ERR_GAIN (a non-finite gain). */
int twr_lqr_init(twr_lqr *c, const twr_real *K, int include_position);

/** The linear law T = -K z.
 *  @param c controller @param state physical state (SI) @param speed_ref m/s
 *  @param torque output, N m; 0 unless the status is ::TWR_CTRL_OK
 *  @return ::TWR_CTRL_OK or ::TWR_CTRL_NONFINITE. */
twr_ctrl_status twr_lqr_control(const twr_lqr *c, const twr_real state[4], twr_real speed_ref,
                                twr_real *torque);

/** Wrap an LFB controller for the rollout. @param out output @param lfb initialised law
 *  @return ::TWR_OK or ::TWR_ERR_NULL. */
int twr_controller_lfb(twr_controller *out, const twr_lfb *lfb);

/** Wrap a linear controller for the rollout (without a cost matrix: see
 *  twr_controller_lqr_cost()). @param out output @param lqr initialised law
 *  @return ::TWR_OK or ::TWR_ERR_NULL. */
int twr_controller_lqr(twr_controller *out, const twr_lqr *lqr);

/** Give a wrapped linear law its cost-to-go matrix, so that the rollouts observe its
 *  V = z' P z (the LQR's Lyapunov function; a placed gain has none).
 *  @param c controller from twr_controller_lqr()
 *  @param P n x n row-major (n = 3, or 4 with position), finite
 *  @return ::TWR_OK, ::TWR_ERR_NULL, ::TWR_ERR_VARIANT (not a linear law) or ::TWR_ERR_GAIN
 *          (a non-finite entry; c is then left unchanged). */
int twr_controller_lqr_cost(twr_controller *c, const twr_real *P);

/** The wrapped law's Lyapunov function V at a physical state, as the rollouts' metrics
 *  observe it: V1 of either LFB law, z' P z of a linear law with its cost matrix.
 *  @param c controller @param state physical state (SI) @param speed_ref m/s
 *  @return V, 1 (NaN for a linear law without P, or a non-finite state). */
twr_real twr_controller_lyapunov(const twr_controller *c, const twr_real state[4],
                                 twr_real speed_ref);

/** Evaluate the wrapped law. @param c controller @param state physical state (SI)
 *  @param speed_ref m/s @param torque output, N m @return a ::twr_ctrl_status. */
twr_ctrl_status twr_control(const twr_controller *c, const twr_real state[4],
                            twr_real speed_ref, twr_real *torque);

/** Time derivative of the physical state, eqs. 1-2 solved by Cramer's rule.
 *  @param p plant @param state (m, m/s, rad, rad/s) @param torque total wheel torque, N m
 *  @param dstate output (m/s, m/s^2, rad/s, rad/s^2); may alias state. */
void twr_dynamics(const twr_params *p, const twr_real state[4], twr_real torque,
                  twr_real dstate[4]);

/** One classical RK4 step with the torque held over the step.
 *  @param p plant @param state (SI) @param torque N m @param dt step, s
 *  @param out output state after dt (SI); may alias state. */
void twr_rk4_step(const twr_params *p, const twr_real state[4], twr_real torque, twr_real dt,
                  twr_real out[4]);

/** Number of samples per member in a rollout's output: n_steps / record_every + 1.
 *  @param cfg settings @return count, or 0 for invalid settings. */
long twr_rollout_n_records(const twr_rollout_config *cfg);

/** Batch rollout of the closed loop from n initial states: fixed-step RK4 with
 *  saturation, continuous or sampled control and decimated output, with exactly the
 *  semantics and operation order of twr.simulate's numpy engine. Members are integrated
 *  in SIMD lanes and a member that ends frees its lane for the next one.
 *  @param plant plant parameters @param ctrl controller @param cfg settings
 *  @param n number of members @param x0 [n][4] initial states (SI)
 *  @param out caller-owned outputs (pointers may be NULL)
 *  @return ::TWR_OK, ::TWR_ERR_NULL, ::TWR_ERR_CONFIG or ::TWR_ERR_VARIANT. */
int twr_rollout(const twr_params *plant, const twr_controller *ctrl,
                const twr_rollout_config *cfg, size_t n, const twr_real *x0,
                twr_rollout_output *out);

/** The same rollout as a plain scalar loop (one member at a time, one state at a time,
 *  through twr_control() and twr_dynamics()): the baseline the batch is measured and
 *  tested against. Arguments and result as twr_rollout(). */
int twr_rollout_scalar(const twr_params *plant, const twr_controller *ctrl,
                       const twr_rollout_config *cfg, size_t n, const twr_real *x0,
                       twr_rollout_output *out);

/** The fast batch kernel: the semantics of twr_rollout(), with the law and the plant
 *  rearranged for speed (fused multiply-adds where the CPU has them, constants folded, one
 *  division per stage, more lanes). It agrees with twr_rollout() to rounding amplified
 *  by the closed loop (tests/tolerances.py FAST_KERNEL), not bit for bit; a member exactly
 *  at a status threshold (fall angle, singular guard) may end one step apart.
 *  It runs both plants (the paper's and the reaction plant) with the three laws (the LFB,
 *  the linear law and the reaction plant's LFB). It accumulates no step metrics and counts
 *  no stiff steps: a call with a metrics array runs twr_rollout() instead. Arguments and
 *  result as twr_rollout(). */
int twr_rollout_fast(const twr_params *plant, const twr_controller *ctrl,
                     const twr_rollout_config *cfg, size_t n, const twr_real *x0,
                     twr_rollout_output *out);

/** Which batch kernel twr_rollout_threads() runs. */
typedef enum twr_kernel {
    TWR_KERNEL_EXACT = 0, /**< twr_rollout(): bit for bit a loop of single calls */
    TWR_KERNEL_FAST = 1   /**< twr_rollout_fast() */
} twr_kernel;

/** twr_rollout() split over threads (contiguous chunks of members; results identical to
 *  twr_rollout()). Not part of the core: built from rollout_threads.c where pthreads
 *  exist. @param n_threads >= 1 (1 runs in the caller's thread)
 *  @return as twr_rollout(), or ::TWR_ERR_THREADS. */
int twr_rollout_parallel(const twr_params *plant, const twr_controller *ctrl,
                         const twr_rollout_config *cfg, size_t n, const twr_real *x0,
                         twr_rollout_output *out, int n_threads);

/** twr_rollout_parallel() with a choice of kernel (results identical to that kernel's on
 *  one thread). @param kernel a ::twr_kernel
 *  @return as twr_rollout(), ::TWR_ERR_VARIANT for an unknown kernel, or ::TWR_ERR_THREADS. */
int twr_rollout_threads(const twr_params *plant, const twr_controller *ctrl,
                        const twr_rollout_config *cfg, size_t n, const twr_real *x0,
                        twr_rollout_output *out, int n_threads, twr_kernel kernel);

/* cffi-end */

#ifdef __cplusplus
}
#endif

#endif /* TWR_TWR_H */
