#!/usr/bin/env bash
# Vendors three.js from web/node_modules/three (the version web/package.json pins; `cd web && npm ci` installs it)
# into embodied_pose/render/viewer/ for the 3D view of report.html:
#
#   three.js          three's ES module build (build/three.core.js + build/three.module.js, verbatim) wrapped into
#                     one classic script that defines window.THREE. The report must work from file://, where
#                     Chromium refuses ES modules (CORS); three >= 0.180 ships no classic build any more (its
#                     build/three.cjs only re-exports the ES module through require()), so the wrapping is done
#                     here: each module becomes a function whose `import {...}` is read from the other module's
#                     exports and whose `export {...}` becomes its return value.
#   THREE_LICENSE.txt three's LICENSE (MIT), unchanged.
#
# Usage: scripts/vendor_three.sh [OUT_DIR]   (default embodied_pose/render/viewer). Re-running gives the same bytes.
# Needs node (it comes with npm).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
three="$root/web/node_modules/three"
out="${1:-$root/embodied_pose/render/viewer}"
if [ ! -f "$three/package.json" ]; then
  echo "error: $three is missing: run 'cd web && npm ci' first" >&2
  exit 1
fi
mkdir -p "$out"
node - "$root/web/package.json" "$three" "$out" <<'EOF'
'use strict';
const fs = require('fs');
const path = require('path');
const [pinFile, three, out] = process.argv.slice(2);

function fail(message) {
  process.stderr.write(`error: ${message}\n`);
  process.exit(1);
}

const pin = JSON.parse(fs.readFileSync(pinFile, 'utf8')).dependencies.three;
const version = JSON.parse(fs.readFileSync(path.join(three, 'package.json'), 'utf8')).version;
if (version !== pin) fail(`web/node_modules/three is ${version} but web/package.json pins ${pin}: run 'cd web && npm ci'`);

// The names of an `export { a, b as c }` / `import { a, b as c }` list -> [[local, exported], ...]
function specifiers(list) {
  return list.split(',').map((s) => s.trim()).filter((s) => s.length > 0).map((s) => {
    const m = /^([A-Za-z_$][\w$]*)(?:\s+as\s+([A-Za-z_$][\w$]*))?$/.exec(s);
    if (!m) fail(`unexpected import/export specifier '${s}'`);
    return [m[1], m[2] || m[1]];
  });
}

// A rollup-built module: its lines, with the top-level import/export statements taken out.
// -> {body, imports: {from: [[imported, local]]}, exports: [[local, exported]], reexports: {from: [[name, exported]]}}
function readModule(file) {
  const text = fs.readFileSync(path.join(three, 'build', file), 'utf8');
  const kept = [];
  const imports = {};
  const reexports = {};
  let exports = null;
  for (const line of text.split('\n')) {
    let m;
    if ((m = /^import \{([^}]*)\} from '\.\/([\w.]+)';$/.exec(line))) {
      imports[m[2]] = specifiers(m[1]);
    } else if ((m = /^export \{([^}]*)\} from '\.\/([\w.]+)';$/.exec(line))) {
      reexports[m[2]] = specifiers(m[1]);
    } else if ((m = /^export \{([^}]*)\};$/.exec(line))) {
      if (exports !== null) fail(`${file}: more than one export list`);
      exports = specifiers(m[1]);
    } else if (/^\s*(import|export)\b/.test(line) || /\bimport\s*\(|\bimport\.meta\b/.test(line)) {
      fail(`${file}: a module statement this script cannot wrap: ${line.slice(0, 120)}`);
    } else {
      kept.push(line);
    }
  }
  if (exports === null) fail(`${file}: no export list`);
  return { body: kept.join('\n'), imports, exports, reexports };
}

const core = readModule('three.core.js');
const main = readModule('three.module.js');
if (Object.keys(core.imports).length || Object.keys(core.reexports).length) fail('three.core.js imports modules');
for (const from of [...Object.keys(main.imports), ...Object.keys(main.reexports)]) {
  if (from !== 'three.core.js') fail(`three.module.js imports ${from}`);
}
const returned = (pairs) => `return {\n${pairs.map(([local, name]) => `\t${name}: ${local},`).join('\n')}\n};`;
const licence = fs.readFileSync(path.join(three, 'LICENSE'), 'utf8');
const copyright = (/^Copyright .*$/m.exec(licence) || fail('LICENSE has no copyright line'))[0];

const mainImports = (main.imports['three.core.js'] || []).map(([name, local]) => `const ${local} = core.${name};`);
const mainExports = [...main.exports, ...(main.reexports['three.core.js'] || []).map(([n, e]) => [`core.${n}`, e])];
const wrapped = [
  '/*!',
  ` * three.js ${version} (https://threejs.org), vendored by embodied-pose's scripts/vendor_three.sh from the npm package`,
  ` * three@${version}: build/three.core.js and build/three.module.js, verbatim, wrapped into one classic script that`,
  ' * defines window.THREE (the report is opened from file://, where browsers refuse ES modules).',
  ` * Licence: MIT. ${copyright}. The full text is in THREE_LICENSE.txt.`,
  ' * Generated file, do not edit: re-run scripts/vendor_three.sh.',
  ' */',
  '(function () {',
  '\'use strict\';',
  '// ---- build/three.core.js',
  'var core = (function () {',
  '\'use strict\';',
  core.body,
  returned(core.exports),
  '})();',
  '// ---- build/three.module.js',
  'var main = (function (core) {',
  '\'use strict\';',
  ...mainImports,
  main.body,
  returned(mainExports),
  '})(core);',
  'window.THREE = main;',
  '})();',
  '',
].join('\n');

function write(name, data) {
  const target = path.join(out, name);
  const tmp = `${target}.part`;
  fs.writeFileSync(tmp, data);
  fs.renameSync(tmp, target);
  process.stdout.write(`${target} (${Buffer.byteLength(data)} bytes)\n`);
}
write('three.js', wrapped);
write('THREE_LICENSE.txt', licence);
EOF
