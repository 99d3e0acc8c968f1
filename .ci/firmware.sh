#!/usr/bin/env bash
# The firmware's microcontroller build, for `.ci/run` to call before the
# tests: installs the thumbv7em-none-eabihf target (Cortex-M4F/M7) and fails
# loudly if it cannot (no silent skip: tests/firmware_symbols.rs needs it),
# builds orrery-firmware for it as a no_std static library with
# panic = "abort", and prints the archive's size. The no-allocator symbol
# check of this archive and of the host one runs in `cargo test --workspace`
# (tests/firmware_symbols.rs, same command and target directory, so the
# build here is reused there), as does the C interface's test
# (firmware/tests/c_launch.rs, needs `cc`).
set -euo pipefail
cd "$(dirname "$0")/.."
TARGET=thumbv7em-none-eabihf

echo "== rustup target add $TARGET"
if ! rustup target add "$TARGET"; then
    echo "error: cannot install the Rust target $TARGET (needed by the firmware build and tests/firmware_symbols.rs)" >&2
    exit 1
fi
if ! rustup target list --installed | grep -qx "$TARGET"; then
    echo "error: $TARGET is not installed after rustup target add" >&2
    exit 1
fi

for tool in nm size readelf cc; do
    if ! command -v "$tool" >/dev/null; then
        echo "error: \`$tool\` is needed by the firmware tests (binutils, a C compiler)" >&2
        exit 1
    fi
done

echo "== orrery-firmware for $TARGET (staticlib, panic = abort)"
CARGO_PROFILE_RELEASE_PANIC=abort cargo rustc -p orrery-firmware --release --lib \
    --crate-type staticlib,rlib --features panic-handler \
    --target "$TARGET" --target-dir target/firmware-symbols
lib=target/firmware-symbols/$TARGET/release/liborrery_firmware.a
test -f "$lib" || { echo "error: $lib was not built" >&2; exit 1; }
ls -l "$lib"
