# camtip simulate --seed 3: 12 measurements, layout box, spread +-0.06 m, 0 gross errors
hole_in_prat:
- 0.1075
- 0.0
- 1.32
tooltip_nominal:
- 0.0
- 0.0
- 0.25
camera_nominal:
  translation:
  - 0.0023
  - 0.1175
  - -0.0101
  quaternion_xyzw:
  - -0.35738390976247747
  - -0.3541499315014889
  - -0.6094211485413064
  - 0.6127482605205594
prior_std:
  translation_m: 0.01
  rotation_rad: 0.035
offset_resolution_m: 0.001
localization_noise:
  translation_m:
  - 0.003
  - 0.001
  - 0.001
  rotation_rad: 0.0035
