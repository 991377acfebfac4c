// Canvas drawing of the page: the robots to scale, the time plots and the phase plane. Each
// function takes the simulation's plain data and draws one frame; nothing here changes state.

import { derived, omega0Boundary, omega1Slice } from './model.js';

export const COLORS = { lfb: '#2563eb', lqr: '#ea580c', ok: '#16a34a', tt: '#dc2626', grid: '#e5e7eb', axis: '#6b7280', ink: '#1f2937' };
export const NAMES = { lfb: 'LFB', lqr: 'LQR' };
const DEG = 180 / Math.PI;

/** Size the canvas to its CSS box times the device pixel ratio; returns the 2-D context in CSS px. */
export function prepare(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth;
  const h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  return { ctx, w, h };
}

/** A "nice" number >= x: 1, 2 or 5 times a power of ten. */
export function niceCeil(x) {
  if (!(x > 0) || !Number.isFinite(x)) return 1;
  const e = 10 ** Math.floor(Math.log10(x));
  const f = x / e;
  return (f <= 1 ? 1 : f <= 2 ? 2 : f <= 5 ? 5 : 10) * e;
}

/** Longest run of ticks or ground marks one axis may draw: every drawing loop is bounded by a
 * count, never by a coordinate that might not advance (x of 1e18 m plus 1 m is x). */
export const MAX_MARKS = 400;

/** Tick values in [lo, hi], about n of them (at most MAX_MARKS; none for a non-finite range). */
export function ticks(lo, hi, n = 4) {
  const step = niceCeil((hi - lo) / n);
  const first = Math.ceil(lo / step);
  const count = Math.floor(hi / step + 1e-9) - first + 1;
  if (!Number.isFinite(count) || count < 1) return [];
  const out = [];
  for (let k = 0; k < Math.min(count, MAX_MARKS); k++) {
    const v = (first + k) * step;
    out.push(Math.abs(v) < 1e-12 * step ? 0 : v);
  }
  return out;
}

/** Farthest the robot view's camera goes from the origin, m: beyond it a robot is drawn at the
 * edge (the run stops long before: sim.js STATE_LIMITS). */
export const CAMERA_LIMIT_M = 1e6;

/** The camera position for a robot at x (m): x clamped to +-CAMERA_LIMIT_M, 0 if not finite. */
export function cameraX(x) {
  if (!Number.isFinite(x)) return 0;
  return Math.max(-CAMERA_LIMIT_M, Math.min(CAMERA_LIMIT_M, x));
}

/** Positions (m) of the ground marks every `spacing` metres over [from, to]: at most MAX_MARKS. */
export function groundMarks(from, to, spacing) {
  const first = Math.floor(from / spacing);
  const count = Math.ceil(to / spacing) - first + 1;
  if (!Number.isFinite(count) || count < 1) return [];
  return Array.from({ length: Math.min(count, MAX_MARKS) }, (_, k) => (first + k) * spacing);
}

function fmtTick(v) {
  const a = Math.abs(v);
  if (a === 0) return '0';
  if (a >= 1e4 || a < 1e-2) return v.toExponential(0);
  return String(Math.round(v * 1000) / 1000);
}

/**
 * The robot to scale: ground with markers every `spacing` metres moving with the robot, wheel
 * with spokes turning as it rolls, body from the axle to 2l with the centre of mass at l, and
 * for the LFB the +-theta_tilde cone. view: {scale (px/m), camX (m)}.
 */
export function drawRobot(canvas, { name, state, params, thetaTilde, torque, torqueLimit, view, pushFlash, status }) {
  const { ctx, w, h } = prepare(canvas);
  const { l, r } = params;
  const s = view.scale;
  const groundY = h - 34;
  const cx = w / 2;
  const X = (x) => cx + (x - cameraX(view.camX)) * s;
  const color = COLORS[name];
  // ground and markers
  ctx.fillStyle = '#f1f5f9';
  ctx.fillRect(0, groundY, w, h - groundY);
  ctx.strokeStyle = '#94a3b8';
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  ctx.moveTo(0, groundY);
  ctx.lineTo(w, groundY);
  ctx.stroke();
  const spacing = niceCeil(90 / s);
  const camX = cameraX(view.camX);
  ctx.font = '11px system-ui, sans-serif';
  ctx.textAlign = 'center';
  for (const m of groundMarks(camX - cx / s, camX + cx / s + spacing, spacing)) {
    const px = X(m);
    const major = Math.abs(Math.round(m / spacing) % 5) === 0;
    ctx.strokeStyle = major ? '#64748b' : '#cbd5e1';
    ctx.beginPath();
    ctx.moveTo(px, groundY);
    ctx.lineTo(px, groundY + (major ? 12 : 7));
    ctx.stroke();
    if (major) {
      ctx.fillStyle = '#64748b';
      ctx.fillText(`${fmtTick(m)} m`, px, groundY + 24);
    }
  }
  // hatch the ground so that motion shows between markers
  ctx.strokeStyle = '#e2e8f0';
  const hatch = spacing / 5;
  for (const m of groundMarks(camX - cx / s, camX + cx / s + hatch, hatch)) {
    const px = X(m);
    ctx.beginPath();
    ctx.moveTo(px, groundY + 3);
    ctx.lineTo(px - 6, groundY + 9);
    ctx.stroke();
  }
  if (!state) return;
  const [x, , theta] = state;
  const ax = X(x);
  const ay = groundY - r * s;
  const dir = [Math.sin(theta), -Math.cos(theta)];
  // theta_tilde cone and the upright
  ctx.setLineDash([4, 4]);
  ctx.lineWidth = 1;
  ctx.strokeStyle = '#cbd5e1';
  ctx.beginPath();
  ctx.moveTo(ax, ay);
  ctx.lineTo(ax, ay - 2.3 * l * s);
  ctx.stroke();
  if (thetaTilde) {
    ctx.strokeStyle = COLORS.tt;
    ctx.globalAlpha = 0.7;
    const L = 2.3 * l * s;
    for (const sgn of [-1, 1]) {
      ctx.beginPath();
      ctx.moveTo(ax, ay);
      ctx.lineTo(ax + sgn * Math.sin(thetaTilde) * L, ay - Math.cos(thetaTilde) * L);
      ctx.stroke();
    }
    ctx.globalAlpha = 1;
    ctx.fillStyle = COLORS.tt;
    ctx.font = '11px system-ui, sans-serif';
    ctx.fillText('θ̃', ax + Math.sin(thetaTilde) * 2.4 * l * s, ay - Math.cos(thetaTilde) * 2.4 * l * s);
  }
  ctx.setLineDash([]);
  // body: a rounded bar from the axle to 2 l
  const bw = Math.max(0.55 * l * s, 8);
  ctx.save();
  ctx.translate(ax, ay);
  ctx.rotate(theta);
  ctx.fillStyle = status === 'fallen' ? '#fca5a5' : shade(color, 0.78);
  ctx.strokeStyle = color;
  ctx.lineWidth = 2;
  roundRect(ctx, -bw / 2, -2 * l * s, bw, 2 * l * s, Math.min(8, bw / 3));
  ctx.fill();
  ctx.stroke();
  // centre of mass symbol at l
  const cr = Math.max(4, Math.min(9, 0.12 * l * s));
  ctx.fillStyle = '#fff';
  ctx.beginPath();
  ctx.arc(0, -l * s, cr, 0, 2 * Math.PI);
  ctx.fill();
  ctx.fillStyle = '#111827';
  ctx.beginPath();
  ctx.moveTo(0, -l * s);
  ctx.arc(0, -l * s, cr, -Math.PI / 2, 0);
  ctx.closePath();
  ctx.fill();
  ctx.beginPath();
  ctx.moveTo(0, -l * s);
  ctx.arc(0, -l * s, cr, Math.PI / 2, Math.PI);
  ctx.closePath();
  ctx.fill();
  ctx.strokeStyle = '#111827';
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.arc(0, -l * s, cr, 0, 2 * Math.PI);
  ctx.stroke();
  ctx.restore();
  // wheel with spokes (rolling: angle x / r)
  const phi = x / r;
  ctx.fillStyle = '#334155';
  ctx.beginPath();
  ctx.arc(ax, ay, r * s, 0, 2 * Math.PI);
  ctx.fill();
  ctx.fillStyle = '#e2e8f0';
  ctx.beginPath();
  ctx.arc(ax, ay, r * s * 0.78, 0, 2 * Math.PI);
  ctx.fill();
  ctx.strokeStyle = '#334155';
  ctx.lineWidth = 2;
  for (let k = 0; k < 3; k++) {
    const a = phi + (k * Math.PI) / 3;
    ctx.beginPath();
    ctx.moveTo(ax - Math.cos(a) * r * s * 0.78, ay - Math.sin(a) * r * s * 0.78);
    ctx.lineTo(ax + Math.cos(a) * r * s * 0.78, ay + Math.sin(a) * r * s * 0.78);
    ctx.stroke();
  }
  ctx.fillStyle = '#334155';
  ctx.beginPath();
  ctx.arc(ax, ay, 3, 0, 2 * Math.PI);
  ctx.fill();
  // torque arc around the wheel: length proportional to |T| / reference torque
  if (Number.isFinite(torque) && torque !== 0) {
    const ref = torqueLimit > 0 ? torqueLimit : Math.max(Math.abs(torque), 1) * 1.5;
    const frac = Math.min(1, Math.abs(torque) / ref);
    const rr = r * s + 7;
    const a0 = -Math.PI / 2;
    const a1 = a0 + Math.sign(torque) * frac * 1.6 * Math.PI;
    ctx.strokeStyle = torqueLimit > 0 && frac >= 0.999 ? '#b45309' : '#0f766e';
    ctx.lineWidth = 3;
    ctx.beginPath();
    ctx.arc(ax, ay, rr, Math.min(a0, a1), Math.max(a0, a1));
    ctx.stroke();
    const tip = [ax + Math.cos(a1) * rr, ay + Math.sin(a1) * rr];
    ctx.fillStyle = ctx.strokeStyle;
    ctx.beginPath();
    ctx.arc(tip[0], tip[1], 4, 0, 2 * Math.PI);
    ctx.fill();
  }
  // push arrow at the top of the body
  if (pushFlash) {
    const top = [ax + dir[0] * 2 * l * s, ay + dir[1] * 2 * l * s];
    const sgn = pushFlash.direction;
    ctx.strokeStyle = '#111827';
    ctx.fillStyle = '#111827';
    ctx.globalAlpha = pushFlash.alpha;
    ctx.lineWidth = 3;
    ctx.beginPath();
    ctx.moveTo(top[0] - sgn * 46, top[1]);
    ctx.lineTo(top[0] - sgn * 10, top[1]);
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(top[0] - sgn * 4, top[1]);
    ctx.lineTo(top[0] - sgn * 14, top[1] - 7);
    ctx.lineTo(top[0] - sgn * 14, top[1] + 7);
    ctx.closePath();
    ctx.fill();
    ctx.globalAlpha = 1;
  }
}

function shade(hex, t) {
  const n = parseInt(hex.slice(1), 16);
  const c = [(n >> 16) & 255, (n >> 8) & 255, n & 255].map((v) => Math.round(v + (255 - v) * t));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

function roundRect(ctx, x, y, w, h, r) {
  ctx.beginPath();
  ctx.moveTo(x + r, y);
  ctx.lineTo(x + w - r, y);
  ctx.quadraticCurveTo(x + w, y, x + w, y + r);
  ctx.lineTo(x + w, y + h - r);
  ctx.quadraticCurveTo(x + w, y + h, x + w - r, y + h);
  ctx.lineTo(x + r, y + h);
  ctx.quadraticCurveTo(x, y + h, x, y + h - r);
  ctx.lineTo(x, y + r);
  ctx.quadraticCurveTo(x, y, x + r, y);
  ctx.closePath();
}

/** A stable symmetric range: grows at once, shrinks only when the data use under a quarter. */
export function stableRange(prev, needed) {
  const want = niceCeil(needed * 1.08);
  if (!prev || want > prev || want < prev / 4) return want;
  return prev;
}

/**
 * Three strips over a sliding time window: pitch (deg) with the +-1 degree band, speed (m/s)
 * with the reference, torque (N m) with the limit. runs: [{name, t, theta, xdot, torque}].
 */
export function drawPlots(canvas, { runs, time, window: span, speedRef, torqueLimit, ranges, pushes }) {
  const { ctx, w, h } = prepare(canvas);
  const t1 = Math.max(time, span);
  const t0 = t1 - span;
  const left = 52;
  const right = 10;
  const gap = 12;
  const stripH = (h - 22 - 2 * gap) / 3;
  const strips = [
    { key: 'theta', label: 'pitch θ (°)', scale: DEG, band: 1, range: 'theta' },
    { key: 'xdot', label: 'speed ẋ (m/s)', scale: 1, ref: speedRef, range: 'xdot' },
    { key: 'torque', label: 'torque T (N m)', scale: 1, limit: torqueLimit, range: 'torque' },
  ];
  const X = (t) => left + ((t - t0) / span) * (w - left - right);
  strips.forEach((st, i) => {
    const top = i * (stripH + gap) + 4;
    // visible extent for the range
    let peak = st.band ?? 0;
    if (st.ref) peak = Math.max(peak, Math.abs(st.ref));
    for (const run of runs) {
      const arr = run[st.key];
      for (let j = arr.length - 1; j >= 0 && run.t[j] >= t0; j--) {
        const v = Math.abs(arr[j] * st.scale);
        if (Number.isFinite(v)) peak = Math.max(peak, v);
      }
    }
    if (st.limit) peak = Math.min(Math.max(peak, 0), st.limit * 1.25) || peak;
    ranges[st.range] = stableRange(ranges[st.range], Math.max(peak, st.band ? 2 : 0.05));
    const R = ranges[st.range];
    const Y = (v) => top + stripH / 2 - (v / R) * (stripH / 2);
    ctx.fillStyle = '#fbfdff';
    ctx.fillRect(left, top, w - left - right, stripH);
    ctx.font = '11px system-ui, sans-serif';
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    for (const v of ticks(-R, R, 4)) {
      ctx.strokeStyle = v === 0 ? '#cbd5e1' : COLORS.grid;
      ctx.lineWidth = 1;
      ctx.beginPath();
      ctx.moveTo(left, Y(v));
      ctx.lineTo(w - right, Y(v));
      ctx.stroke();
      ctx.fillStyle = COLORS.axis;
      ctx.fillText(fmtTick(v), left - 5, Y(v));
    }
    if (st.band) {
      ctx.fillStyle = 'rgba(22,163,74,0.13)';
      ctx.fillRect(left, Y(st.band), w - left - right, Y(-st.band) - Y(st.band));
    }
    if (st.ref !== undefined) dashed(ctx, left, w - right, Y(st.ref), '#64748b');
    if (st.limit) {
      dashed(ctx, left, w - right, Y(st.limit), '#b45309');
      dashed(ctx, left, w - right, Y(-st.limit), '#b45309');
    }
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, w - left - right, stripH);
    ctx.clip();
    for (const p of pushes) {
      if (p.t < t0) continue;
      ctx.strokeStyle = 'rgba(17,24,39,0.35)';
      ctx.beginPath();
      ctx.moveTo(X(p.t), top);
      ctx.lineTo(X(p.t), top + stripH);
      ctx.stroke();
    }
    for (const run of runs) {
      const arr = run[st.key];
      ctx.strokeStyle = COLORS[run.name];
      ctx.lineWidth = 1.8;
      ctx.beginPath();
      let started = false;
      let j = run.t.length - 1;
      while (j > 0 && run.t[j - 1] >= t0) j--;
      for (; j < run.t.length; j++) {
        const v = arr[j] * st.scale;
        if (!Number.isFinite(v)) continue;
        const y = Math.max(top - 2, Math.min(top + stripH + 2, Y(v)));
        if (started) ctx.lineTo(X(run.t[j]), y);
        else ctx.moveTo(X(run.t[j]), y);
        started = true;
      }
      ctx.stroke();
    }
    ctx.restore();
    ctx.textAlign = 'left';
    ctx.textBaseline = 'top';
    ctx.fillStyle = COLORS.ink;
    ctx.font = '600 11.5px system-ui, sans-serif';
    ctx.fillText(st.label, left + 30, top + 3);
  });
  // time axis
  ctx.font = '11px system-ui, sans-serif';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'top';
  ctx.fillStyle = COLORS.axis;
  for (const t of ticks(t0, t1, 10)) ctx.fillText(`${fmtTick(t)}`, X(t), h - 16);
  ctx.textAlign = 'left';
  ctx.fillText('t (s)', 4, h - 16);
}

function dashed(ctx, x0, x1, y, color) {
  ctx.save();
  ctx.setLineDash([5, 4]);
  ctx.strokeStyle = color;
  ctx.lineWidth = 1.2;
  ctx.beginPath();
  ctx.moveTo(x0, y);
  ctx.lineTo(x1, y);
  ctx.stroke();
  ctx.restore();
}

/**
 * Phase plane (theta deg, thetadot deg/s): Omega_0 filled, the Omega_1 slice at the LFB
 * robot's current speed dashed, +-theta_tilde, and each run's trajectory with its current point.
 */
export function drawPhase(canvas, { runs, params, lfb, showRegion, speedRef, ranges }) {
  const { ctx, w, h } = prepare(canvas);
  const left = 48;
  const bottom = 26;
  const top = 8;
  const right = 10;
  const tt = lfb.thetaTilde;
  // the region of the LFB law of the scenario's plant (model.js lawShape)
  const plant = lfb.plant ?? 'paper';
  const boundary = omega0Boundary(params, lfb.gains.k1, 241, plant);
  const lfbRun = runs.find((r) => r.name === 'lfb');
  let slice = [];
  if (showRegion && lfbRun && lfbRun.state) {
    const d = derived(params);
    slice = omega1Slice(params, lfb.gains, (lfbRun.state[1] - speedRef) / d.speedScale, 241, plant);
  }
  let xPeak = showRegion ? tt * DEG * 1.12 : 10;
  let yPeak = showRegion ? Math.max(...boundary.map((p) => p[1])) * DEG * 1.15 : 20;
  for (const run of runs) {
    for (let j = 0; j < run.theta.length; j++) {
      xPeak = Math.max(xPeak, Math.abs(run.theta[j] * DEG) * 1.05);
      yPeak = Math.max(yPeak, Math.abs(run.thetadot[j] * DEG) * 1.05);
    }
  }
  ranges.phaseX = Math.min(stableRange(ranges.phaseX, Math.min(xPeak, 100)), 100);
  ranges.phaseY = stableRange(ranges.phaseY, yPeak);
  const RX = ranges.phaseX;
  const RY = ranges.phaseY;
  const X = (th) => left + ((th * DEG + RX) / (2 * RX)) * (w - left - right);
  const Y = (td) => top + ((RY - td * DEG) / (2 * RY)) * (h - top - bottom);
  ctx.fillStyle = '#fbfdff';
  ctx.fillRect(left, top, w - left - right, h - top - bottom);
  ctx.font = '11px system-ui, sans-serif';
  for (const v of ticks(-RX, RX, 6)) {
    ctx.strokeStyle = v === 0 ? '#cbd5e1' : COLORS.grid;
    ctx.beginPath();
    ctx.moveTo(X(v / DEG), top);
    ctx.lineTo(X(v / DEG), h - bottom);
    ctx.stroke();
    ctx.fillStyle = COLORS.axis;
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    ctx.fillText(fmtTick(v), X(v / DEG), h - bottom + 3);
  }
  for (const v of ticks(-RY, RY, 6)) {
    ctx.strokeStyle = v === 0 ? '#cbd5e1' : COLORS.grid;
    ctx.beginPath();
    ctx.moveTo(left, Y(v / DEG));
    ctx.lineTo(w - right, Y(v / DEG));
    ctx.stroke();
    ctx.fillStyle = COLORS.axis;
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    ctx.fillText(fmtTick(v), left - 4, Y(v / DEG));
  }
  ctx.textAlign = 'right';
  ctx.textBaseline = 'bottom';
  ctx.fillText('θ (°)', w - right - 2, h - bottom - 2);
  ctx.textAlign = 'left';
  ctx.textBaseline = 'top';
  ctx.fillText('θ̇ (°/s)', left + 4, top + 2);
  ctx.save();
  ctx.beginPath();
  ctx.rect(left, top, w - left - right, h - top - bottom);
  ctx.clip();
  if (showRegion) {
    // Omega_0: the upper boundary left to right, the mirror image back, closed along +-tt.
    ctx.fillStyle = 'rgba(22,163,74,0.18)';
    ctx.strokeStyle = 'rgba(21,128,61,0.85)';
    ctx.lineWidth = 1.3;
    ctx.beginPath();
    ctx.moveTo(X(-tt), Y(0));
    for (const [th, td] of boundary) ctx.lineTo(X(th), Y(td));
    ctx.lineTo(X(tt), Y(0));
    for (let i = boundary.length - 1; i >= 0; i--) ctx.lineTo(X(boundary[i][0]), Y(-boundary[i][1]));
    ctx.lineTo(X(-tt), Y(0));
    ctx.closePath();
    ctx.fill();
    ctx.stroke();
    if (slice.length > 1) {
      ctx.setLineDash([6, 4]);
      ctx.strokeStyle = '#15803d';
      ctx.lineWidth = 1.6;
      ctx.beginPath();
      slice.forEach(([th, lo], i) => (i ? ctx.lineTo(X(th), Y(lo)) : ctx.moveTo(X(th), Y(lo))));
      for (let i = slice.length - 1; i >= 0; i--) ctx.lineTo(X(slice[i][0]), Y(slice[i][2]));
      ctx.closePath();
      ctx.stroke();
      ctx.setLineDash([]);
    }
    ctx.setLineDash([5, 4]);
    ctx.strokeStyle = COLORS.tt;
    ctx.lineWidth = 1.4;
    for (const sgn of [-1, 1]) {
      ctx.beginPath();
      ctx.moveTo(X(sgn * tt), top);
      ctx.lineTo(X(sgn * tt), h - bottom);
      ctx.stroke();
    }
    ctx.setLineDash([]);
    ctx.fillStyle = COLORS.tt;
    // the label beside the +theta_tilde line, on its left when the line is near the edge
    const label = `θ̃ = ${(tt * DEG).toFixed(1)}°`;
    const roomRight = w - right - X(tt) > ctx.measureText(label).width + 8;
    ctx.textAlign = roomRight ? 'left' : 'right';
    ctx.fillText(label, X(tt) + (roomRight ? 4 : -4), top + 16);
  }
  for (const run of runs) {
    ctx.strokeStyle = COLORS[run.name];
    ctx.lineWidth = 1.6;
    ctx.beginPath();
    for (let j = 0; j < run.theta.length; j++) {
      const px = X(run.theta[j]);
      const py = Y(run.thetadot[j]);
      if (j) ctx.lineTo(px, py);
      else ctx.moveTo(px, py);
    }
    ctx.stroke();
    if (run.state) {
      ctx.fillStyle = COLORS[run.name];
      ctx.beginPath();
      ctx.arc(X(run.state[2]), Y(run.state[3]), 4.5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.strokeStyle = '#fff';
      ctx.lineWidth = 1.5;
      ctx.stroke();
    }
  }
  ctx.restore();
}

