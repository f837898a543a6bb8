#!/usr/bin/env bash
# The real-GPU check, run on a lent device machine with .device and .gl carried (prepared
# here by scripts/device-prepare.sh): the GPU noise, render and embedding tests against the CPU
# reference, then the 1024^2 boot frame benchmark (raw, real-time, cached, CPU). Outputs go
# to $OUT (the device tool's folder) or out/device.
set -uo pipefail
cd "$(dirname "$0")/.."
for f in .gl/*.deb; do
    [ -e "$f" ] && dpkg -x "$f" /
done
ldconfig 2>/dev/null
nvidia_icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [ -e "$nvidia_icd" ] && ! ls /usr/share/vulkan/icd.d/*nvidia* >/dev/null 2>&1; then
    export VK_DRIVER_FILES=$nvidia_icd
    export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
fi
built=$(cat .device/built_in)
if [ "$built" != "$PWD" ] && [ ! -e "$built" ]; then
    mkdir -p "$(dirname "$built")"
    ln -s "$PWD" "$built"
fi
export WGPU_BACKEND=${WGPU_BACKEND:-vulkan}
out=${OUT:-out/device}
mkdir -p "$out"
(nvidia-smi -L || true) 2>&1 | tee "$out/device.txt"
status=0
.device/gpu_noise --nocapture 2>&1 | tee "$out/gpu_noise.txt" || status=1
.device/gpu_render --nocapture 2>&1 | tee "$out/gpu_render.txt" || status=1
.device/examples --nocapture 2>&1 | tee "$out/examples.txt" || status=1
.device/gpu_bench --bench frame_boot_1024 2>&1 | tee "$out/bench.txt" || status=1
exit $status
