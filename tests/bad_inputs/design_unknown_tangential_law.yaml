part:
  generator: box
  parameters:
    width: 40 mm
    height: 40 mm
granular:
  material: maize
  shape: disk
  size:
    diameter: 5 mm
  count: 30
run:
  duration: 0.05 s
  contact: {normal: linear, tangential: sticky}
analysis:
  transient: 0.01 s
output:
  video: false
