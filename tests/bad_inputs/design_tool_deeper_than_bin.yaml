part:
  generator: wide_blade
  parameters:
    rake_angle: 45 deg
    depth: 300 mm
    bin_depth: 250 mm
granular:
  material: maize
  shape: disk
  size:
    diameter: 5 mm
  count: 30
run:
  duration: 0.05 s
analysis:
  transient: 0.01 s
output:
  video: false
