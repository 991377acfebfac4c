// The built WebAssembly module (dist/twr.wasm, `make build`) for the unit tests.
import { readFileSync } from 'node:fs';
import { createEngine } from '../../src/js/engine.js';

export async function loadEngine() {
  const url = new URL('../../dist/twr.wasm', import.meta.url);
  let bytes;
  try {
    bytes = readFileSync(url);
  } catch {
    throw new Error('dist/twr.wasm is missing: run `make build` in web/ (or `make web`) first');
  }
  return createEngine(bytes);
}
