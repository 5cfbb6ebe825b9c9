# Best design of `workbench optimise cell_wheel.yaml`; see report.md.
name: cell_wheel-trial1
description: best design of optimisation cell_wheel (part.parameters.cell_length=11.2693
  mm, part.parameters.cell_depth=9.23655 mm, part.parameters.cell_count=10)
part:
  generator: cell_wheel
  parameters:
    wheel_diameter: 60 mm
    cell_count: 10
    cell_shape: semicircular
    cell_length: 11.2693 mm
    cell_depth: 9.23655 mm
    speed: 30 rpm
    hopper_width: 90 mm
    hopper_height: 120 mm
    hopper_outlet_width: 48 mm
granular:
  material: maize
  shape: disk
  size:
    diameter: 8 mm
    std: 0.3 mm
  count: 100
  inlet:
    rate: 8 Hz
    region:
    - - -30 mm
      - 125 mm
    - - 30 mm
      - 125 mm
    - - 30 mm
      - 135 mm
    - - -30 mm
      - 135 mm
run:
  duration: 10 s
  contact:
    normal: linear
    rolling: constant
  capacity:
    wall_contacts_per_particle: 12
analysis:
  forward_speed: 1.0 m/s
  transient: 1.0 s
output:
  video: false
  fps: 30
