#!/usr/bin/env bash
# Rebuilds the vendored three.js bundle from the npm registry's packages, at the versions
# package-lock.json pins: robline/view/vendor/three.min.js (one IIFE script defining the
# global RoblineThree) and the licence beside it. Needs Node.js and npm; nothing else in
# robline does (the bundle is committed, so `pip install` needs no npm).
set -euo pipefail
cd "$(dirname "$0")"
npm ci --no-audit --no-fund
version=$(node -p 'JSON.parse(require("fs").readFileSync("node_modules/three/package.json")).version')
out=../robline/view/vendor
./node_modules/.bin/esbuild entry.js --bundle --minify --format=iife \
  --global-name=RoblineThree --legal-comments=none \
  --banner:js="/* three.js ${version} (MIT licence, three.js authors: LICENSE.three beside this file) and its OrbitControls, bundled by robline/viewer/build.sh */" \
  --outfile="$out/three.min.js"
cp node_modules/three/LICENSE "$out/LICENSE.three"
echo "$version" > "$out/THREE_VERSION"
