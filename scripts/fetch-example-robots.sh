#!/usr/bin/env bash
# Fetches other robots' URDFs (the original HyQ, Solo12, ANYmal B and C) from the
# example-robot-data package on PyPI into target/example-robots/, for the loader tests, and the
# collision meshes of HyQ (COLLADA) and Solo12 (STL) into target/example-robots/example-robot-data/
# (the package their URDFs name: `--package-path target/example-robots` finds them).
# Nothing fetched is committed.
set -euo pipefail
cd "$(dirname "$0")/.."
dest=target/example-robots
if [ -f "$dest/.complete-meshes" ]; then exit 0; fi
tmp=$(mktemp -d)
python3 -m pip download --quiet --no-deps -d "$tmp" example-robot-data==6.0.0
mkdir -p "$dest"
python3 - "$tmp" "$dest" <<'PY'
import sys, zipfile, glob, os
tmp, dest = sys.argv[1], sys.argv[2]
wheel = glob.glob(os.path.join(tmp, "*.whl"))[0]
wanted = {
    "hyq_description/robots/hyq_no_sensors.urdf": "hyq.urdf",
    "solo_description/robots/solo12.urdf": "solo12.urdf",
    "anymal_b_simple_description/robots/anymal.urdf": "anymal_b.urdf",
    "anymal_b_simple_description/robots/anymal-kinova.urdf": "anymal_b_kinova.urdf",
    "anymal_c_simple_description/urdf/anymal.urdf": "anymal_c.urdf",
}
with zipfile.ZipFile(wheel) as z:
    for name in z.namelist():
        for suffix, out in wanted.items():
            if name.endswith(suffix):
                with open(os.path.join(dest, out), "wb") as f:
                    f.write(z.read(name))
        # The meshes, under the package's own layout (share/example-robot-data/robots/...).
        for folder in ("hyq_description/meshes/", "solo_description/meshes/stl/"):
            marker = "share/example-robot-data/robots/" + folder
            if marker in name and not name.endswith("/"):
                rel = "example-robot-data/robots/" + name.split("share/example-robot-data/robots/", 1)[1]
                os.makedirs(os.path.dirname(os.path.join(dest, rel)), exist_ok=True)
                with open(os.path.join(dest, rel), "wb") as f:
                    f.write(z.read(name))
PY
rm -rf "$tmp"
touch "$dest/.complete-meshes"
ls "$dest"
