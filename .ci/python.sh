#!/usr/bin/env bash
# The Python package (python/): build the wheel from this clone with
# maturin, install it into the virtual environment (.venv in the
# repository, shared with .ci/fmu.sh, reused if present) beside pinned
# pandas, NumPy, pyarrow, Dask distributed and pytest, then run pytest on
# python/tests (the bindings, and the distributed sweep on a local Dask
# cluster of worker processes). The tests compare against the orrery CLI,
# built here too. Fails loudly on any error, including "no tests collected".
set -euo pipefail
cd "$(dirname "$0")/.."

MATURIN_VERSION=1.16.0
NUMPY_VERSION=2.4.6
PANDAS_VERSION=3.1.2
PYARROW_VERSION=26.0.1
DASK_VERSION=2026.11.0
PYTEST_VERSION=9.2.0
VENV=.venv

echo "== python virtual environment ($VENV)"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "maturin==$MATURIN_VERSION" "numpy==$NUMPY_VERSION" "pandas==$PANDAS_VERSION" \
    "pyarrow==$PYARROW_VERSION" "dask[distributed]==$DASK_VERSION" "pytest==$PYTEST_VERSION"
"$VENV/bin/python" -c "import maturin, numpy, pandas, pyarrow, dask, distributed, pytest; \
print('numpy', numpy.__version__, '/ pandas', pandas.__version__, '/ pyarrow', pyarrow.__version__, \
'/ dask', dask.__version__, '/ distributed', distributed.__version__, '/ pytest', pytest.__version__)"
"$VENV/bin/maturin" --version

target_dir=$(cargo metadata --format-version 1 --no-deps \
    | "$VENV/bin/python" -c "import json, sys; print(json.load(sys.stdin)['target_directory'])")
wheels="$target_dir/wheels/orrery-python"
rm -rf "$wheels"

# First the CLI (built by .ci/fmu.sh already: nothing to do), then the
# wheel: the other order would relink the CLI after the wheel build.
echo "== cargo build --profile test --bin orrery (the CLI the tests compare with)"
cargo build --profile test --bin orrery
# ORRERY_BIN may name another build (a target directory shared by several
# checkouts holds the last one linked at debug/orrery).
export ORRERY_BIN="${ORRERY_BIN:-$target_dir/debug/orrery}"
if [ ! -x "$ORRERY_BIN" ]; then
    echo "error: $ORRERY_BIN was not built" >&2
    exit 1
fi

# The wheel is built with the settings of the test profile (optimised, see
# Cargo.toml), which `cargo test --workspace` has compiled every dependency
# with already, so only the workspace crates under the extension (orrery-fmu,
# orrery: built for this package alone, cargo sees their dependencies
# changed) and the extension itself are compiled: ~25 s on a quiet machine. Not
# `--profile test` itself: maturin builds through `cargo rustc`, for which
# the test profile means "compile the test harness" (an executable, not a
# loadable module). The dev profile with the test profile's one difference
# (opt-level 2) is the same profile to cargo: same settings, same `debug`
# directory, so the artifacts are shared.
echo "== maturin build (the wheel, from this clone; test-profile settings)"
CARGO_PROFILE_DEV_OPT_LEVEL=2 "$VENV/bin/maturin" build --manifest-path python/Cargo.toml \
    --profile dev --interpreter "$VENV/bin/python" --out "$wheels"
shopt -s nullglob
built=("$wheels"/orrery-*.whl)
if [ ${#built[@]} -ne 1 ]; then
    echo "error: expected one wheel in $wheels, found ${#built[@]}" >&2
    exit 1
fi
echo "built ${built[0]##*/}"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    --force-reinstall --no-deps "${built[0]}"

# From the repository root: the tests import the installed wheel (the
# python/orrery sources, without the compiled extension, are not on the path).
echo "== pytest python/tests"
status=0
"$VENV/bin/python" -m pytest python/tests -p no:cacheprovider -rA -q || status=$?
case $status in
    0) ;;
    5) echo "error: pytest collected no tests in python/tests" >&2; exit 1 ;;
    *) echo "error: pytest failed with exit status $status" >&2; exit "$status" ;;
esac
