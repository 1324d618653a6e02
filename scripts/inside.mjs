// Whether `file` is `dir` or lies below it: path-separator aware, so web/ does not admit web2/.
// Shared by scripts/serve.mjs and its test (tests/serve_fuzz.mjs).
import { isAbsolute, relative } from 'node:path';

export function inside(dir, file) {
  const rel = relative(dir, file);
  return rel === '' || (!rel.startsWith('..') && !isAbsolute(rel));
}
