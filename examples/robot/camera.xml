<?xml version="1.0"?>
<root>
  <camera>
    <name>Camera</name>
    <image_width>640</image_width>
    <image_height>480</image_height>
    <model>
      <type>perspectiveProjWithoutDistortion</type>
      <px>606.6</px>
      <py>605.5</py>
      <u0>320.6</u0>
      <v0>243.5</v0>
    </model>
  </camera>
</root>
