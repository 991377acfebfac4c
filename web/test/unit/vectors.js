// Loads the vectors that the Python library wrote for the page (test/vectors/web.json).
import { readFileSync } from 'node:fs';

export const vectors = JSON.parse(
  readFileSync(new URL('../vectors/web.json', import.meta.url), 'utf8'),
);

export function robot(name) {
  const entry = vectors.robots.find((r) => r.name === name);
  if (!entry) throw new Error(`no robot ${name} in the vectors`);
  return entry;
}
