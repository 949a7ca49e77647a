#!/usr/bin/env bash
# Installs what the wgpu preview's tests need on a machine without a GPU: Mesa's lavapipe
# (a CPU Vulkan driver) with the Vulkan loader, and Xvfb for the window smoke test.
# Does nothing when they are already there. Debian/Ubuntu (apt-get) only.
set -euo pipefail
need=()
ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 || need+=(mesa-vulkan-drivers)
ldconfig -p 2>/dev/null | grep -q 'libvulkan.so.1' || need+=(libvulkan1)
command -v xvfb-run >/dev/null 2>&1 || need+=(xvfb)
command -v xauth >/dev/null 2>&1 || need+=(xauth)
if [ ${#need[@]} -eq 0 ]; then
  exit 0
fi
"$(dirname "$0")/apt-install.sh" setup-preview "${need[@]}"
