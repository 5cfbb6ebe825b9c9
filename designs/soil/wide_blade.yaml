# Wide blade in a bed of sandy loam, longitudinal section (plane strain): the blade enters the bin at
# 0.5 m/s, 50 mm deep, and runs 0.5 m along it. The bed is settled once to the bulk density below and
# cached (workbench.soil_bin): a rake_angle or depth variant reuses it.
# `python -m workbench.cli run designs/soil/wide_blade.yaml --set part.parameters.rake_angle=60deg`
name: wide_blade
description: 300 mm wide, 250 mm long blade at 45 deg rake, 50 mm deep, 0.5 m/s through a 600 x 120 mm bin of sandy loam
part:
  generator: wide_blade
  parameters:
    rake_angle: 45 deg
    depth: 50 mm
    blade_length: 250 mm
    thickness: 8 mm
    speed: 0.5 m/s
    working_width: 300 mm
    bin_length: 600 mm
    bin_depth: 120 mm
    wall_height: 40 mm
  bodies:
    tool: {material: steel_65mn}
  domain: [-300 mm, -150 mm, 650 mm, 300 mm]   # room above the bin for the soil the blade lifts
granular:
  material: sandy_loam
  shape: disk
  size: {diameter: 8 mm, std: 1.6 mm}
  soil_bin:
    bulk_density: 2150 kg/m^3   # solid area fraction 0.827 x 2600 kg/m^3 (a 2D bed: see workbench.soil_bin)
    tolerance: 20 kg/m^3
run:
  duration: 1.0 s
  dt_fraction: 0.05   # 20 steps per collision time: a soil bed's indices scatter as much under a 5 % change of dt
  contact: {normal: linear, rolling: constant}
analysis:
  transient: 0.2 s
output:
  video: true
  fps: 30
