# Transverse section of a wedge furrow opener in moist clay loam: the 40 deg wedge sinks 50 mm into a
# 300 x 100 mm bin in 0.5 s and rises out again by 1 s, leaving its furrow (workbench.analysis.tillage
# measures depth, top width, area, ridges). The bed settles once at the soil's own friction and is cached.
name: opener_cross_section
description: 40 deg wedge opener sinking 50 mm into moist clay loam, transverse section, 300 x 100 mm bin
part:
  generator: opener_section
  parameters:
    profile: wedge
    included_angle: 40 deg
    depth: 50 mm
    profile_height: 90 mm
    start_height: 10 mm
    sink_time: 0.5 s
    bin_length: 300 mm
    bin_depth: 100 mm
    wall_height: 40 mm
  bodies:
    tool: {material: steel_65mn}
  domain: [-200 mm, -130 mm, 200 mm, 250 mm]   # room above the bin for the soil the wedge throws
granular:
  material: clay_loam_moist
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
