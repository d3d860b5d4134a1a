#!/usr/bin/env bash
# Rebuilds src/report/vendor/three.min.js, the part of three.js (MIT, https://threejs.org) that the
# replay page (`hyq-gpu view`) embeds: npm's three at the pinned version, bundled by esbuild into
# one classic script that defines the global THREE (classic, so that the page runs from file://
# under its Content-Security-Policy with no module loading). Needs node and npm; run from anywhere.
set -euo pipefail
THREE_VERSION=0.187.0
ESBUILD_VERSION=0.28.2
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
npm init -y >/dev/null
npm install --no-audit --no-fund --silent "three@$THREE_VERSION" "esbuild@$ESBUILD_VERSION"
cat > entry.js <<'JS'
export {
  AmbientLight, ArrowHelper, BoxGeometry, BufferAttribute, BufferGeometry, Color,
  CylinderGeometry, DirectionalLight, DoubleSide, GridHelper, Group, HemisphereLight, Matrix4,
  Mesh, MeshLambertMaterial, PerspectiveCamera, Scene, SphereGeometry, Vector3, WebGLRenderer,
} from "three";
export { OrbitControls } from "three/addons/controls/OrbitControls.js";
JS
npx esbuild entry.js --bundle --format=iife --global-name=THREE --minify --target=es2020 \
    --legal-comments=inline --outfile=three.min.js
{
    echo "/* three.js $THREE_VERSION, MIT License, copyright three.js authors (three.LICENSE beside this file);"
    echo "   bundled for hyq-gpu by scripts/vendor-three.sh. */"
    cat three.min.js
} > "$root/src/report/vendor/three.min.js"
cp node_modules/three/LICENSE "$root/src/report/vendor/three.LICENSE"
echo "wrote $root/src/report/vendor/three.min.js ($(wc -c < "$root/src/report/vendor/three.min.js") bytes)"
