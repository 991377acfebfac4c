// End-to-end harness: the built page served by `twr web` (the real command), a real headless
// Chromium driven by playwright-core. Chromium missing: the tests skip with the install command,
// except under CI=true, where they fail.
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

export const WEB = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const ROOT = path.resolve(WEB, '..');
export const ARTIFACTS = path.join(ROOT, 'test-artifacts');
export const PYTHON = process.env.PYTHON || 'python3';
export const INSTALL_HINT = 'apt-get install chromium';

// $CHROMIUM, when set, is the only candidate (to point at another build, or to check the skip).
const CANDIDATES = process.env.CHROMIUM ? [process.env.CHROMIUM] : ['/usr/bin/chromium', '/usr/bin/chromium-browser'];

export const LAUNCH_ARGS = [
  '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
];

/** The Chromium executable, or null. */
export function findChromium() {
  return CANDIDATES.find((p) => existsSync(p)) ?? null;
}

/** Why the end-to-end tests cannot run here (null when they can). Throws under CI=true. */
export function skipReason() {
  let reason = null;
  if (!findChromium()) reason = `Chromium not found (looked at ${CANDIDATES.join(', ')}); install it: ${INSTALL_HINT}`;
  else if (!existsSync(path.join(WEB, 'node_modules', 'playwright-core'))) reason = 'playwright-core is not installed; run `npm ci` in web/';
  if (reason && process.env.CI === 'true') throw new Error(`end-to-end tests cannot run under CI=true: ${reason}`);
  return reason;
}

/** Start `twr web --port 0` and resolve with {url, stop()}. */
export function startServer() {
  return new Promise((resolve, reject) => {
    const child = spawn(PYTHON, ['-m', 'twr.cli', 'web', '--port', '0'], { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    let err = '';
    const timer = setTimeout(() => reject(new Error(`twr web did not start: ${err || out}`)), 15000);
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (m) {
        clearTimeout(timer);
        resolve({ url: m[0], stop: () => child.kill('SIGINT') });
      }
    });
    child.stderr.on('data', (d) => { err += d; });
    child.on('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`twr web exited with ${code}: ${err.trim()}`));
    });
  });
}

/** Launch Chromium with a fresh profile; resolve with {context, close()}. */
export async function launch() {
  const { chromium } = await import('playwright-core');
  const profile = mkdtempSync(path.join(tmpdir(), 'twr-e2e-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: findChromium(), headless: true, args: LAUNCH_ARGS,
    viewport: { width: 1440, height: 960 },
  });
  // The page must not load anything from the network: only the local server may answer.
  await context.route(/^(?!http:\/\/127\.0\.0\.1:)/, (route) => route.abort());
  return {
    context,
    close: async () => {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

/** The library's answer: run web/tools/settle_time.py for a scenario. */
export function librarySettleTimes(spec) {
  const res = spawnSync(PYTHON, [path.join(WEB, 'tools', 'settle_time.py'), JSON.stringify(spec)], { encoding: 'utf8', cwd: ROOT });
  if (res.status !== 0) throw new Error(`settle_time.py failed: ${res.stderr}`);
  return JSON.parse(res.stdout);
}
