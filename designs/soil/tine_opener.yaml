# Narrow tine (hoe opener) in drier clay loam, longitudinal section: a 60 deg chisel 60 mm deep at
# 0.5 m/s through a 500 x 120 mm bin. The bed settles once under gravity at the soil's own friction (no
# bulk_density target: the run log reports the density reached) and is cached for every tine variant:
# `python -m workbench.cli compare designs/soil/tine_opener.yaml --vary part.parameters.rake_angle=45deg,60deg,75deg`
name: tine_opener
description: 25 mm tine at 60 deg rake, 60 mm deep, 0.5 m/s through a 500 x 120 mm bin of clay loam (drier)
part:
  generator: tine
  parameters:
    rake_angle: 60 deg
    depth: 60 mm
    shank_width: 25 mm
    tip_length: 50 mm
    shank_height: 80 mm
    speed: 0.5 m/s
    working_width: 25 mm
    bin_length: 500 mm
    bin_depth: 120 mm
    wall_height: 40 mm
  bodies:
    tool: {material: steel_65mn}
  domain: [-150 mm, -150 mm, 550 mm, 300 mm]   # room above the bin for the soil the tine lifts
granular:
  material: clay_loam_dry
  shape: disk
  size: {diameter: 8 mm, std: 0.8 mm}
  soil_bin: {}
run:
  duration: 1.0 s
  dt_fraction: 0.05   # 20 steps per collision time: a soil bed's indices scatter as much under a 5 % change of dt
  contact: {normal: linear, rolling: constant}
analysis:
  transient: 0.2 s
output:
  video: true
  fps: 30
