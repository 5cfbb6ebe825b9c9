# Brazilian test of a bonded clod of clay loam (a lab test for calibration, not a part design: `workbench lab`).
# A disc of bonded disks is squeezed between two platens until it splits; sigma_t = 2 F / (pi D t) from the
# peak force of the section. Match a lab tensile strength by varying bonds.tensile_strength (and the
# stiffnesses for the modulus), e.g. `--set bonds.tensile_strength="60 kPa"`.
name: brazilian
test: brazilian
description: 100 mm disc of bonded clay loam (8 mm disks) split at 5 mm/s
material: clay_loam_dry
overrides: {}
wall_material: steel
size: {diameter: 8 mm}
contact: {normal: linear, rolling: none}
specimen_diameter: 100 mm
bonds:
  normal_stiffness: 150 MPa/m     # k_n per area: with the 8 x 8 mm section about the disks' contact stiffness
  shear_stiffness: 50 MPa/m
  tensile_strength: {mean: 40 kPa, sd: 10 kPa}
  shear_strength: {mean: 40 kPa, sd: 10 kPa}
  radius_multiplier: 1
  gap: 0.01 mm                    # lattice neighbours touch; this catches rounding
platen_speed: 5 mm/s
max_displacement: 10 mm
samples: 200
random_seed: 1
