// Written by web/tools/gen_web_vectors.py from the twr library and web_abi.py; do not
// edit. `make -C web vectors` rewrites it, `check-vectors` fails when it drifts.

/** Defaults of the page from the Python library (twr.design, twr.params, the LQR). */
export const DEFAULTS = Object.freeze({"theta_tilde_deg": 70.0, "reaction_theta_tilde_deg": 89.0, "plant": "paper", "gains": "designed", "robot": {"M": 43.0, "m": 2.8, "I": 0.09, "Ip": 1.3, "l": 0.19, "r": 0.2, "g": 9.81}, "presets": {"paper": {"M": 43.0, "m": 2.8, "I": 0.09, "Ip": 1.3, "l": 0.19, "r": 0.2, "g": 9.81}, "hobby": {"M": 1.3, "m": 0.08, "I": 0.003681, "Ip": 0.0084, "l": 0.089, "r": 0.045, "g": 9.81}}, "singular_guard": 0.001, "lqr_stable_margin": 1e-12, "instruments": {"gyro": {"noise_std": 0.0008726646259971648, "bias": 0.017453292519943295, "bias_std": 0.0, "bias_walk": 0.00017453292519943296}, "accelerometer": {"noise_std": 0.04, "height": 0.1}, "encoder": {"counts_per_rev": 1920}, "seed": 0}, "complementary": {"time_constant": 0.5, "bias_gain": 0.5, "speed_time_constant": 0.0, "compensate": true}, "kalman": {"torque_std": 0.1}, "kalman_min_variance": 1e-08});

/** Index of each slot of the wasm argument array web_io() (web/wasm/twr_web_io.h). */
export const IO = Object.freeze({"M": 0, "m": 1, "I": 2, "Ip": 3, "l": 4, "r": 5, "g": 6, "KIND": 7, "K1": 8, "KD": 9, "KV": 10, "KW": 11, "GUARD": 12, "K3": 13, "DT": 16, "TORQUE_LIMIT": 17, "HOLD_STEPS": 18, "FALL_ANGLE": 19, "SPEED_REF": 20, "VARIANT": 21, "POSITION": 22, "K4": 23, "PLANT": 27, "STATE": 0, "TORQUE": 0, "SIZE": 32});
