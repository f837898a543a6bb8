#!/usr/bin/env bash
# Prepares the real-GPU check for a lent device machine (see scripts/device-check.sh): that
# machine has no Rust toolchain, so the GPU test and benchmark binaries are built here,
# stripped, and put in .device/ with the Vulkan/EGL loader packages in .gl/ (both git-ignored
# through .git/info/exclude). Then run, with the device tool, carrying .device and .gl:
#   bash scripts/device-check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
for dir in /.device/ /.gl/; do
    grep -qxF "$dir" .git/info/exclude || echo "$dir" >>.git/info/exclude
done
mkdir -p .device
build() {
    # The executable path from cargo's "Executable <target> (<path>)" lines.
    cargo "$@" 2>&1 | sed -n 's/.*Executable .*(\(.*\))$/\1/p'
}
bench=$(build bench --bench gpu --no-run)
tests=$(build test --release --test gpu_noise --test gpu_render --test examples --no-run)
strip -o .device/gpu_bench "$bench"
for t in $tests; do
    strip -o ".device/$(basename "$t" | sed 's/-[0-9a-f]*$//')" "$t"
done
# The binaries find meshes/ and tests/reference/ through the folder they were built in.
pwd >.device/built_in
if [ ! -d .gl ]; then
    mkdir -p .gl /tmp/amd64/partial
    o='-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=/tmp/amd64'
    # shellcheck disable=SC2086
    apt-get $o update -qq
    # shellcheck disable=SC2086
    (cd .gl && apt-get $o download -qq libvulkan1 libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2)
fi
ls -la .device .gl
