#!/usr/bin/env bash
# Create (or remove) a SocketCAN virtual bus for running `vecu plant` and `vecu ecu` as
# separate processes: sudo tools/scripts/vcan.sh [vcan0] [--down]
set -euo pipefail
dev="${1:-vcan0}"
if [ "${2:-}" = "--down" ]; then
  ip link del dev "$dev"
  exit 0
fi
modprobe vcan 2>/dev/null || true
if ! ip link show "$dev" >/dev/null 2>&1; then
  ip link add dev "$dev" type vcan
fi
# 500 kbit/s classic CAN has no meaning on vcan, but a short TX queue makes a full buffer
# (ENOBUFS) observable as on real hardware
ip link set dev "$dev" txqueuelen 64
ip link set up "$dev"
ip -details link show "$dev"
