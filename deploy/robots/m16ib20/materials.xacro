<?xml version="1.0" ?>
<!-- The two colours m16ib20_macro.xacro asks of fanuc_resources' urdf/common_materials.xacro
     (not part of the copied files): FANUC yellow for the arm, black for the flange link. -->
<robot xmlns:xacro="http://wiki.ros.org/xacro">
  <xacro:macro name="material_fanuc_yellow">
    <material name="fanuc_yellow">
      <color rgba="0.96 0.76 0.13 1.0"/>
    </material>
  </xacro:macro>
  <xacro:macro name="material_fanuc_black">
    <material name="fanuc_black">
      <color rgba="0.15 0.15 0.15 1.0"/>
    </material>
  </xacro:macro>
</robot>
