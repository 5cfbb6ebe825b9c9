part:
  generator: fluted_roller
  parameters:
    roller_diameter: 50 mm
    flute_depth: 14 mm
granular:
  material: npk_compound
  shape: disk
  size: {diameter: 3.5 mm, std: 0.35 mm}
  count: 50
run:
  duration: 0.05 s
analysis:
  transient: 0.01 s
output:
  video: false
