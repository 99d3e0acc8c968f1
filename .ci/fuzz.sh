#!/usr/bin/env bash
# Coverage-guided fuzzing (cargo-fuzz, libFuzzer, nightly toolchain): builds
# every target under fuzz/ once, then runs each for a fixed budget on a
# temporary copy of its checked-in corpus (fuzz/corpus/<target>/; the
# repository is never written). Any crash, panic, timeout or out-of-memory
# fails the run, naming the target and keeping the crashing input. A missing
# nightly toolchain or cargo-fuzz that cannot be installed fails too: the
# step never skips itself.
#
#   bash .ci/fuzz.sh                      # every target, 30 s each
#   FUZZ_SECONDS=3600 bash .ci/fuzz.sh    # the long run of the README
#   bash .ci/fuzz.sh dsl_text fmu_calls   # some targets only
set -euo pipefail
cd "$(dirname "$0")/.."

CARGO_FUZZ_VERSION=0.13.2
SECONDS_PER_TARGET="${FUZZ_SECONDS:-30}"
ALL_TARGETS=(dsl_text dsl_structured scenario_toml sweep_toml fmu_calls firmware_c)
if [ "$#" -gt 0 ]; then TARGETS=("$@"); else TARGETS=("${ALL_TARGETS[@]}"); fi

fail() { echo "FUZZ FAILED: $*" >&2; exit 1; }

if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "== no nightly toolchain: installing it (rustup)"
    rustup toolchain install nightly --profile minimal \
        || fail "the nightly toolchain (needed by cargo-fuzz's sanitizers) cannot be installed"
fi
if [ "$(cargo fuzz --version 2>/dev/null | awk '{print $2}')" != "$CARGO_FUZZ_VERSION" ]; then
    echo "== installing cargo-fuzz $CARGO_FUZZ_VERSION"
    cargo install cargo-fuzz --version "$CARGO_FUZZ_VERSION" --locked \
        || fail "cargo-fuzz $CARGO_FUZZ_VERSION cannot be installed"
fi
echo "== $(cargo +nightly --version); cargo-fuzz $(cargo fuzz --version | awk '{print $2}')"

# Release with debug assertions and the address sanitizer (cargo-fuzz's
# defaults); 16 codegen units instead of 1 make the first build several
# minutes shorter for slightly slower executions. The binaries are run
# directly: `cargo fuzz run` would rebuild them with its default flags.
echo "== cargo +nightly fuzz build --codegen-units 16 (every target)"
cargo +nightly fuzz build --codegen-units 16 || fail "the fuzz targets do not build"
host="$(rustc +nightly -vV | sed -n 's/^host: //p')"
bin="fuzz/target/$host/release"

work="$(mktemp -d "${TMPDIR:-/tmp}/orrery-fuzz.XXXXXX")"
failed=()
for t in "${TARGETS[@]}"; do
    [ -d "fuzz/corpus/$t" ] || fail "no corpus fuzz/corpus/$t for target $t"
    mkdir -p "$work/$t/corpus" "$work/$t/artifacts"
    cp -R "fuzz/corpus/$t/." "$work/$t/corpus/"
    echo "== fuzz $t for ${SECONDS_PER_TARGET} s ($(ls "$work/$t/corpus" | wc -l) seed inputs)"
    # -timeout: one input running longer than 20 s is a failure (a hang);
    # -rss_limit_mb: libFuzzer's default, written out.
    [ -x "$bin/$t" ] || fail "no binary $bin/$t for target $t"
    if ! "$bin/$t" "$work/$t/corpus" \
        -max_total_time="$SECONDS_PER_TARGET" -timeout=20 -rss_limit_mb=2048 \
        -artifact_prefix="$work/$t/artifacts/" -print_final_stats=1 \
        >"$work/$t/log" 2>&1; then
        tail -n 60 "$work/$t/log" >&2
        echo "FUZZ FAILED: target $t; crashing input(s):" >&2
        for a in "$work/$t/artifacts/"*; do
            [ -e "$a" ] || continue
            echo "  $a (base64 below; reproduce: $bin/$t <file>)" >&2
            base64 "$a" | head -c 20000 >&2
            echo >&2
        done
        failed+=("$t")
    else
        grep -E '^#[0-9]+ +DONE|stat::number_of_executed_units|stat::peak_rss_mb' "$work/$t/log" || true
    fi
done

if [ "${#failed[@]}" -gt 0 ]; then
    fail "${failed[*]} (logs and inputs kept in $work)"
fi
rm -rf "$work"
echo "== fuzzing: ${#TARGETS[@]} targets, ${SECONDS_PER_TARGET} s each, no crash"
