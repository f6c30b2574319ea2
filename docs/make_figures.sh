#!/usr/bin/env bash
# Regenerates every figure the README shows, from the bundled models, with the
# release build: `bash docs/make_figures.sh` from the repository's top folder.
# SVG, whose text any viewer renders with its own fonts (plotters' PNG rasteriser
# drops glyphs that reach left of their origin, such as "j", with some fonts).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/geared_rotor_monitor
rig=config/double_helical_rig.yaml

"$bin" campbell --model config/double_helical_rig_paper.yaml --from-rpm 0 --to-rpm 11000 \
    --steps 111 --max-frequency-hz 2400 --quiet --plot docs/campbell_double_helical_rig.svg >/dev/null
"$bin" check-model --model "$rig" --plot docs/rig_geometry.svg >/dev/null
"$bin" response --model "$rig" --unbalance input:2:100 --probe input:2:major --probe output:3:major \
    --from-rpm 1000 --to-rpm 40000 --steps 391 --quiet --plot docs/rig_bode.svg >/dev/null
"$bin" response --model "$rig" --excitation mesh --ste-um 1 --from-rpm 2000 --to-rpm 6000 \
    --steps 401 --quiet --plot docs/rig_mesh_force.svg >/dev/null
"$bin" modal --model "$rig" --speed-rpm 6000 --plot-mode 25 docs/rig_mode_shape.svg >/dev/null
"$bin" stability --model "$rig" --speed-rpm 4000 --node input:3 --plot docs/rig_stability.svg >/dev/null
"$bin" simulate --model "$rig" --speed-rpm 5000 --duration-s 0.1 --ste-um 1 \
    --out target/figures/rig_simulate.csv --plot docs/rig_simulate.svg >/dev/null
echo "figures written to docs/"
