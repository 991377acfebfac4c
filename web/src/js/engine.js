// The physics of the page: the C library (csrc/src) compiled to WebAssembly with the glue of
// web/wasm/twr_web.c. A robot is a slot of the module; it advances in chunks through the
// library's own twr_rollout(), so the page shows what twr.simulate computes. The argument array
// is laid out as generated.js says (the same table as web/wasm/twr_web_io.h), and error texts
// are the library's own (twr_error_message).

import { IO } from './generated.js';

/** Rollout status codes (twr_sim_status, = twr.simulate.SimStatus). */
export const SIM = { RUNNING: 0, FELL: 1, SINGULAR: 2, NONFINITE: 3 };

const ROBOT_KEYS = ['M', 'm', 'I', 'Ip', 'l', 'r', 'g'];

/** The plants of the library (twr_plant_kind, = twr.plants.PLANTS): 'paper' is eqs. 1-2 as
 * printed, 'reaction' the motor between body and wheels (the body feels -T). */
export const PLANTS = { paper: 0, reaction: 1 };

/** Controller kinds of the glue (twr_controller_kind): the paper's LFB law, the LQR and the
 * LFB law re-derived for the reaction plant. */
const KINDS = { lfb: 0, lqr: 1, lfb_reaction: 2 };

/** Instantiate the module from its bytes (an ArrayBuffer or a typed array). */
export async function createEngine(bytes) {
  const { instance } = await WebAssembly.instantiate(bytes, {});
  // A WASI reactor (the ziglang build) runs its initialisers once, before any other export.
  instance.exports._initialize?.();
  return new Engine(instance.exports);
}

export class Engine {
  constructor(exports) {
    this.x = exports;
    this.maxRecords = exports.web_max_records();
    this.precisionBits = exports.web_precision_bits();
    if (exports.web_io_size() !== IO.SIZE) {
      throw new Error(`twr.wasm has an argument array of ${exports.web_io_size()} reals, generated.js ${IO.SIZE}: rebuild the page`);
    }
  }

  // Views are made anew on each use: memory.buffer is replaced if the memory ever grows.
  io() {
    return new Float64Array(this.x.memory.buffer, this.x.web_io(), IO.SIZE);
  }

  /** The library's text for a negative error code (twr_error_message). */
  errorMessage(code) {
    const bytes = new Uint8Array(this.x.memory.buffer);
    const start = this.x.web_error_message(code);
    let end = start;
    while (end < bytes.length && bytes[end] !== 0) end++;
    return new TextDecoder().decode(bytes.subarray(start, end));
  }

  /** A robot in slot 0 or 1. */
  robot(slot) {
    return new Robot(this, slot);
  }
}

export class Robot {
  constructor(engine, slot) {
    this.engine = engine;
    this.slot = slot;
  }

  /**
   * Configure: params {M, m, I, Ip, l, r, g}; plant ('paper', the default, or 'reaction');
   * controller {kind: 'lfb', gains, guard, variant (0 corrected, the default; 1 as printed)},
   * {kind: 'lfb_reaction', gains, guard} (the reaction plant's law) or {kind: 'lqr', K (3
   * gains on xdot - xdot_ref, theta, thetadot, or 4 with the position first)}; dt (s),
   * torqueLimit (N m, 0 none), holdSteps (0 continuous), fallAngle (rad), speedRef (m/s).
   * Any law runs on either plant. Throws an Error with the library's message when it refuses.
   */
  configure({ params, plant = 'paper', controller, dt, torqueLimit, holdSteps, fallAngle, speedRef }) {
    if (!Object.hasOwn(PLANTS, plant) || !Object.hasOwn(KINDS, controller.kind)) {
      throw new Error(`unknown plant ${plant} or controller kind ${controller.kind}`);
    }
    const io = this.engine.io();
    io.fill(0);
    for (const k of ROBOT_KEYS) io[IO[k]] = params[k];
    io[IO.PLANT] = PLANTS[plant];
    io[IO.KIND] = KINDS[controller.kind];
    if (controller.kind !== 'lqr') {
      const g = controller.gains;
      io[IO.K1] = g.k1; io[IO.KD] = g.kd; io[IO.KV] = g.kv; io[IO.KW] = g.kw;
      io[IO.GUARD] = controller.guard;
      io[IO.VARIANT] = controller.variant ?? 0;
    } else {
      const position = controller.K.length === 4;
      io[IO.POSITION] = position ? 1 : 0;
      io.set(controller.K, position ? IO.K4 : IO.K3);
    }
    io[IO.DT] = dt; io[IO.TORQUE_LIMIT] = torqueLimit; io[IO.HOLD_STEPS] = holdSteps;
    io[IO.FALL_ANGLE] = fallAngle; io[IO.SPEED_REF] = speedRef;
    const err = this.engine.x.web_setup(this.slot);
    if (err !== 0) throw new Error(`the library refused the settings: ${this.engine.errorMessage(err)}`);
    this.kind = controller.kind;
    this.plant = plant;
  }

  setState(state) {
    this.engine.io().set(state, IO.STATE);
    this.engine.x.web_set_state(this.slot);
  }

  getState() {
    this.engine.x.web_get_state(this.slot);
    return Array.from(this.engine.io().subarray(IO.STATE, IO.STATE + 4));
  }

  setSpeedRef(v) {
    this.engine.x.web_set_speed_ref(this.slot, v);
  }

  /**
   * Advance by nChunks chunks of chunkSteps physics steps. Returns {status, endStep, states
   * (Float64Array [(nChunks+1)*4]), torques, saturated} with the samples at the chunk
   * boundaries, the first at the state before the call (NaN after an end).
   */
  advance(nChunks, chunkSteps) {
    const x = this.engine.x;
    const status = x.web_advance(this.slot, nChunks, chunkSteps);
    if (status < 0) throw new Error(`rollout refused: ${this.engine.errorMessage(status)}`);
    const n = nChunks + 1;
    const buf = x.memory.buffer;
    return {
      status,
      endStep: x.web_end_step(),
      states: new Float64Array(buf, x.web_states(), n * 4).slice(),
      torques: new Float64Array(buf, x.web_torques(), n).slice(),
      saturated: new Uint8Array(buf, x.web_saturated(), n).slice(),
    };
  }

  /** Whether the current state is in Omega_1 of the LFB law (either), by the library's monitor. */
  inRegion() {
    return this.engine.x.web_in_region(this.slot) === 1;
  }

  /** V1 of the LFB law (either) at the current state. */
  v1() {
    return this.engine.x.web_v1(this.slot);
  }

  /** The law at the current state: {status (twr_ctrl_status), torque (N m)}. */
  control() {
    const status = this.engine.x.web_control(this.slot);
    return { status, torque: this.engine.io()[IO.TORQUE] };
  }

  /** v of eq. 16 at the current state (the paper's LFB; unguarded, it overflows at theta_tilde). */
  lfbV() {
    return this.engine.x.web_lfb_v(this.slot);
  }

  /** Time derivative of the current state under a torque (N m), on the robot's plant. */
  dynamics(torque) {
    this.engine.x.web_dynamics(this.slot, torque);
    return Array.from(this.engine.io().subarray(IO.STATE, IO.STATE + 4));
  }

  /** The current state after one RK4 step of dt (s) with the torque held, on the robot's plant
   * (state unchanged). */
  rk4Step(torque, dt) {
    this.engine.x.web_rk4_step(this.slot, torque, dt);
    return Array.from(this.engine.io().subarray(IO.STATE, IO.STATE + 4));
  }
}
