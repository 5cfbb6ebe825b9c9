# Outer fluted roller fertiliser meter (外槽轮排肥器) metering compound NPK granules.
# Run with `workbench run designs/fluted_roller_meter.yaml`; the table and metrics.json give the dosing
# indices (g/rev, g/s, windowed flow CV, pulsation peak against z n / 60, flute fill, torque, damage).
name: fluted_roller_meter
description: 50 mm roller, 10 semicircular flutes 14 x 7 mm, 30 mm working length, NPK granules at 30 rpm
part:
  generator: fluted_roller
  parameters:
    roller_diameter: 50 mm
    flute_count: 10
    flute_profile: semicircular
    flute_width: 14 mm
    flute_depth: 7 mm
    working_length: 30 mm
    tongue_gap: 6 mm
    tongue_end_angle: -100 deg  # the lip just past the lowest point: the flutes empty over a 14.5 mm outlet
    speed: 30 rpm
    hopper_width: 90 mm
    hopper_height: 50 mm
granular:
  material: npk_compound
  shape: disk
  size: {diameter: 3.5 mm, std: 0.35 mm}
  count: 130                 # below what the fill region takes for any draw of sizes
  inlet:                     # faster than the roller takes granules away: the hopper stays full (the
    rate: 80 Hz              # granules due wait until there is room), so the flutes fill as from a full hopper
    region: [[-40 mm, 52 mm], [40 mm, 52 mm], [40 mm, 58 mm], [-40 mm, 58 mm]]  # 10 mm below the rim
run:
  duration: 5 s
  contact: {normal: linear, rolling: constant}
  stepper: serial            # a few hundred disks: one lane is as fast as two (docs/performance.md)
analysis:
  transient: 1 s
output:
  video: false
