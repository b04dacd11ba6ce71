<?xml version="1.0"?>
<!-- The part whose pose cMo the camera localises (frame part/base_link), with the plate
     that carries the calibration hole. -->
<robot name="part">
  <link name="part/base_link"/>
  <link name="part/plate_link"/>
  <joint name="part/plate_joint" type="fixed">
    <parent link="part/base_link"/>
    <child link="part/plate_link"/>
    <origin xyz="0 0 1.3" rpy="0 0 0"/>
  </joint>
</robot>
