#!/usr/bin/env bash
# Expands m16ib20_macro.xacro (ROS-Industrial's, copied unchanged) into the plain URDF
# m16ib20.urdf beside it, as ROS-Industrial's own urdf/m16ib20.xacro does (prefix ""), with
# xacro from PyPI (`pip install xacro`, 2.2.0 used) and no ROS install:
# - the macro's `$(find fanuc_resources)` include is pointed at materials.xacro here;
# - its `package://fanuc_m16ib_support/meshes/m16ib20/{visual,collision}/` mesh paths become
#   `collision/`, relative to the URDF (the visual meshes are byte-identical to the collision
#   ones), so a viewer that loads the URDF by URL finds the meshes beside it.
# Usage: deploy/robots/m16ib20/expand-urdf.sh [XACRO]   (XACRO defaults to `xacro` on PATH)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
xacro="${1:-xacro}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
sed -e 's|\$(find fanuc_resources)/urdf/common_materials.xacro|materials.xacro|' \
  "$here/m16ib20_macro.xacro" >"$tmp/m16ib20_macro.xacro"
cp "$here/materials.xacro" "$tmp/"
cat >"$tmp/m16ib20.xacro" <<'XML'
<?xml version="1.0" ?>
<robot name="fanuc_m16ib20" xmlns:xacro="http://wiki.ros.org/xacro">
  <xacro:include filename="m16ib20_macro.xacro"/>
  <xacro:fanuc_m16ib20 prefix=""/>
</robot>
XML
(cd "$tmp" && "$xacro" m16ib20.xacro) |
  sed -e 's|package://fanuc_m16ib_support/meshes/m16ib20/[a-z]*/|collision/|' \
    -e "s|$tmp/||g" >"$here/m16ib20.urdf"
grep -q 'filename="collision/link_6.stl"' "$here/m16ib20.urdf"
echo "wrote $here/m16ib20.urdf"
