# Direct shear box of sandy loam (a lab test for calibration, not a part design: `workbench lab`).
# The lower half is fixed, the upper half moves along the shear plane at shear_speed after the bed has
# consolidated under a dead-weight cap; each normal stress starts from the same settled bed, and three or
# more give the Mohr-Coulomb envelope (friction angle and cohesion intercept, with their fit errors).
# `python -m workbench.cli lab designs/soil/shear_box.yaml --set overrides.friction=0.3`
name: shear_box
test: shear_box
description: 200 mm direct shear box of sandy loam at 5, 10 and 15 kPa, 20 mm of shear at 10 mm/s
material: sandy_loam
overrides: {}                # any material parameter, e.g. {friction: 0.5, adhesion_ratio: 0.2}
wall_material: steel
size: {diameter: 8 mm, std: 0.8 mm}
contact: {normal: linear, rolling: constant}
box:
  length: 200 mm             # inside length of both halves
  half_height: 50 mm         # each half; the shear plane between them
  fill_height: 80 mm         # soil surface above the floor before the cap is laid on
normal_stresses: [5 kPa, 10 kPa, 15 kPa]
shear_speed: 10 mm/s
shear_displacement: 20 mm
samples: 60                  # points of each shear curve
random_seed: 1
