name: range_outside
design: ../../designs/cell_wheel_meter.yaml
variables:
  part.parameters.cell_length: {min: 1 mm, max: 14 mm}
objectives:
  - {metric: qualified_index, direction: maximise}
trials: 3
