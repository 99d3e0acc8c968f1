#!/usr/bin/env bash
# FMU tests through the real importer: FMPy from the Python package registry
# in a virtual environment (.venv in the repository, reused if present),
# the generic FMU library (test profile), the orrery CLI, then pytest on
# fmu/tests (which exports the FMUs and computes orrery's reference run).
# Fails loudly on any error, including "no tests collected".
set -euo pipefail
cd "$(dirname "$0")/.."

FMPY_VERSION=0.3.32
VENV=.venv

echo "== python virtual environment ($VENV)"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "fmpy==$FMPY_VERSION" pytest
"$VENV/bin/python" -c "import fmpy, pytest; print('fmpy', fmpy.__version__, '/ pytest', pytest.__version__)"

# The test profile (optimised, see Cargo.toml): `cargo test --workspace`
# has built every dependency and the CLI with it already, so only the
# library's cdylib is left to link.
echo "== cargo build --profile test -p orrery-fmu (the FMU binary)"
cargo build --profile test -p orrery-fmu
echo "== cargo build --profile test --bin orrery (the exporter and the reference simulator)"
cargo build --profile test --bin orrery

target_dir=$(cargo metadata --format-version 1 --no-deps \
    | "$VENV/bin/python" -c "import json, sys; print(json.load(sys.stdin)['target_directory'])")
export ORRERY_FMU_LIBRARY="$target_dir/debug/liborrery_fmu.so"
export ORRERY_BIN="$target_dir/debug/orrery"
for f in "$ORRERY_FMU_LIBRARY" "$ORRERY_BIN"; do
    if [ ! -f "$f" ]; then
        echo "error: $f was not built" >&2
        exit 1
    fi
done

echo "== pytest fmu/tests"
status=0
"$VENV/bin/python" -m pytest fmu/tests -p no:cacheprovider -rA -q || status=$?
case $status in
    0) ;;
    5) echo "error: pytest collected no tests in fmu/tests" >&2; exit 1 ;;
    *) echo "error: pytest failed with exit status $status" >&2; exit "$status" ;;
esac
