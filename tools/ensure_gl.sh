#!/bin/sh
# pyvista needs libEGL/libGL to render off-screen. When running as root on Debian and they are
# missing, install them; otherwise do nothing (figures then fall back to matplotlib only).
if ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' && ldconfig -p 2>/dev/null | grep -q 'libGL.so.1'; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing libegl1 libgl1-mesa-dri for off-screen pyvista renders"
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl1 libgl1-mesa-dri) >/dev/null 2>&1 \
    || echo "could not install libegl1 libgl1-mesa-dri; pyvista renders will be skipped"
else
  echo "libEGL/libGL not found; pyvista renders will be skipped (matplotlib figures are unaffected)"
fi
