#!/usr/bin/env bash
# fiberlod's check of a hardware GPU: builds what it needs, then
#   1. the GPU/CPU agreement tests (every shader against its CPU twin), and
#   2. `fiberlod bench` on the four scenes at 1920x1080, and
#   3. `fiberlod bench --isa` on the same scenes (ACO on RADV null devices,
#      where Mesa's RADV is installed),
# and prints the adapter, every method's ms per frame on every scene, each
# measured ratio to naive beside ACO's predicted ratio, and vmf's ms
# against its texture-rate floor on this GPU (README, "Checking a hardware GPU").
#
#   scripts/gpu-check.sh [--size WxH] [--frames N] [--out DIR] [--no-tests] [--profile P]
#
# --size     frame size of the bench (default 1920x1080; CI runs 160x90 on
#            lavapipe to show that the script works)
# --frames   timed frames per method (default 10)
# --out      where the bench's JSON and logs go (default target/gpu-check)
# --no-tests skip step 1
# --profile  cargo profile to build and run (default release; CI passes dev,
#            which its test build has already compiled)
#
# Needs a Rust toolchain (cargo) and a Vulkan, Metal or DX12 driver; on a
# machine without network access build first, elsewhere, and copy target/release/fiberlod
# and target/gpu-check/agreement-tests: the script uses them when cargo is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

size=1920x1080
frames=10
out=target/gpu-check
tests=1
profile=release
while [ $# -gt 0 ]; do
    case "$1" in
        --size) size=${2:?--size needs WxH}; shift 2 ;;
        --frames) frames=${2:?--frames needs a number}; shift 2 ;;
        --out) out=${2:?--out needs a folder}; shift 2 ;;
        --no-tests) tests=0; shift ;;
        --profile) profile=${2:?--profile needs a cargo profile}; shift 2 ;;
        -h|--help) sed -n '2,25p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "gpu-check: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
done
case "$size" in
    *x*) ;;
    *) echo "gpu-check: --size must be WxH, e.g. 1920x1080 (got '$size')" >&2; exit 2 ;;
esac
mkdir -p "$out"
export CARGO_TERM_COLOR=never
t_start=$(date +%s)
dir=$profile
# `cargo test` builds dev's tests under the test profile (which inherits dev),
# and its binaries into target/debug.
test_profile=(--profile "$profile")
if [ "$profile" = dev ]; then
    dir=debug
    test_profile=()
fi
bin=target/$dir/fiberlod
agreement=target/gpu-check/agreement-tests

if command -v cargo >/dev/null 2>&1; then
    echo "== build ($profile)"
    # One build of every test target and of the binary, as `cargo test` makes
    # them (so CI's test build is reused as it is); cargo names the files.
    json=$(cargo test "${test_profile[@]}" -q --workspace --no-run --message-format=json 2>/dev/null) || {
        echo "gpu-check: the build failed; run cargo test --workspace --no-run to see why" >&2
        exit 1
    }
    pick() { # kind, name, whether the profile is a test build
        printf '%s\n' "$json" | grep "\"kind\":\[\"$1\"\]" | grep "\"name\":\"$2\"" |
            grep "\"profile\":{[^}]*\"test\":$3}" | sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -n 1
    }
    built=$(pick bin fiberlod false)
    exe=$(pick lib fiberlod_wgpu true)
    if [ -z "$built" ] || [ -z "$exe" ]; then
        echo "gpu-check: cargo reported no fiberlod binary or fiberlod-wgpu test binary" >&2
        exit 1
    fi
    bin=$built
    mkdir -p "$(dirname "$agreement")"
    cp "$exe" "$agreement"
else
    echo "== no cargo here: using the prebuilt $bin$([ "$tests" = 1 ] && echo " and $agreement")"
fi
for f in "$bin" $([ "$tests" = 1 ] && echo "$agreement"); do
    if [ ! -x "$f" ]; then
        echo "gpu-check: $f is missing; install a Rust toolchain (https://rustup.rs) or copy it from a build" >&2
        exit 1
    fi
done
t_built=$(date +%s)

status=0
if [ "$tests" = 1 ]; then
    echo "== GPU/CPU agreement tests (fiberlod-wgpu)"
    if "$agreement" >"$out/agreement.log" 2>&1; then
        grep -E '^test result:' "$out/agreement.log"
    else
        status=1
        grep -E '^test .*FAILED|^test result:|panicked' "$out/agreement.log" || true
        echo "gpu-check: agreement tests FAILED; the whole log is $out/agreement.log"
    fi
fi
t_tested=$(date +%s)

echo "== bench at $size, $frames frames (fiberlod bench)"
for scene in plane-ortho plane-persp dress tablecloth; do
    if ! "$bin" bench "scenes/$scene.toml" --size "$size" --frames "$frames" \
        --json "$out/$scene.json" >"$out/$scene.log" 2>&1; then
        status=1
        echo "gpu-check: bench of $scene FAILED:"
        tail -n 5 "$out/$scene.log"
    fi
done
t_bench=$(date +%s)

# ACO's prediction of the same shaders (the mesh pass as each scene compiles
# it). Without RADV the step says so and the check goes on: the model is
# what is being checked, not this machine.
isa_ok=1
for scene in plane-ortho plane-persp dress tablecloth; do
    if ! "$bin" bench --isa "scenes/$scene.toml" --json "$out/isa-$scene.json" >"$out/isa-$scene.log" 2>&1; then
        isa_ok=0
        echo "gpu-check: no ACO prediction: $(tail -n 1 "$out/isa-$scene.log")"
        break
    fi
done

echo
grep -m 1 '^GPU: ' "$out/plane-persp.log" || grep -h -m 1 '^GPU: ' "$out"/*.log | head -n 1 || true
echo
echo "ms per frame at $size (median of $frames; ratio to naive):"
printf '%-12s' "method"
for scene in plane-ortho plane-persp dress tablecloth; do printf ' %22s' "$scene"; done
echo
for method in naive toksvig moments vmf-paper vmf; do
    printf '%-12s' "$method"
    for scene in plane-ortho plane-persp dress tablecloth; do
        cell=$(sed -n "s/^| $method | \([0-9.]*\) ms | \([0-9.]*\)× |.*/\1 ms (\2×)/p" "$out/$scene.log" 2>/dev/null)
        printf ' %22s' "${cell:--}"
    done
    echo
done
if [ "$isa_ok" = 1 ]; then
    # The mesh pass's inverse throughput over naive's, per chip, from the
    # Markdown that `bench --isa` prints (its last column's third ratio).
    predicted() { # log, chip, method
        awk -v chip="$2" -v m="$3" '
            /^[a-z0-9]+ \(/ { here = ($1 == chip) }
            here && $0 ~ "^\\| mesh \\| " m " \\|" { n = split($0, c, "|"); split(c[n - 1], r, ","); gsub(/[ ×]/, "", r[3]); print r[3]; exit }
        ' "$1"
    }
    echo
    echo "measured ratio to naive here, beside ACO's predicted one (mesh pass, inverse throughput; navi21 / vega10):"
    printf '%-12s' "method"
    for scene in plane-ortho plane-persp dress tablecloth; do printf ' %28s' "$scene"; done
    echo
    for method in naive toksvig moments vmf-paper vmf; do
        printf '%-12s' "$method"
        for scene in plane-ortho plane-persp dress tablecloth; do
            got=$(sed -n "s/^| $method | [0-9.]* ms | \([0-9.]*\)× |.*/\1/p" "$out/$scene.log" 2>/dev/null)
            n21=$(predicted "$out/isa-$scene.log" navi21 "$method")
            v10=$(predicted "$out/isa-$scene.log" vega10 "$method")
            printf ' %28s' "${got:--}× vs ${n21:--}× / ${v10:--}×"
        done
        echo
    done
fi
echo
echo "vmf against its texture-rate floor:"
for scene in plane-ortho plane-persp dress tablecloth; do
    line=$(grep -m 1 '^this GPU ' "$out/$scene.log" 2>/dev/null || true)
    layers=$(sed -n 's/^| vmf | [0-9.]* ms | [0-9.]*× | \([0-9.]*\) |.*/\1/p' "$out/$scene.log" 2>/dev/null)
    echo "  $scene (${layers:-?} layers per pixel): ${line:-no result}"
done
echo
echo "build $((t_built - t_start)) s, tests $((t_tested - t_built)) s, bench $((t_bench - t_tested)) s," \
    "ACO $(($(date +%s) - t_bench)) s;" \
    "JSON and logs in $out/"
exit $status
