# Optimise the cells of a poor cell wheel (cell_wheel_start.yaml: oversized cells, many doubles) for the
# qualified index under the DB32/T 1023-class thresholds (multiple and miss <= 8 %, damage <= 1.5 %).
# Run with: workbench optimise designs/optimise/cell_wheel.yaml [--workers 2 | --scheduler tcp://HOST:8786]
# Each trial is 2 replicates (two random fills) of 3 s simulated (2 s after the transient: 6-12 spacings
# each at 30 rpm with 6-12 cells), short enough for 40 trials in about an hour on two CPU cores; the
# indices of such short runs are coarse, so the best design is confirmed on a 10 s run with a fresh fill.
name: cell_wheel
description: cell length, depth and count of a 60 mm maize cell wheel at 30 rpm, for the qualified index
design: cell_wheel_start.yaml
variables:
  part.parameters.cell_length: {min: 8 mm, max: 14 mm}
  part.parameters.cell_depth: {min: 5 mm, max: 15 mm}
  part.parameters.cell_count: {min: 6, max: 12, integer: true}   # deep cells with many cells leave no web:
                                                                  # such trials fail at once and count
objectives:
  - {metric: qualified_index, direction: maximise}
constraints:
  - {metric: multiple_index, max: 8}
  - {metric: miss_index, max: 8}
  - {metric: damage_rate, max: 1.5}
replicates: 2
trials: 40
seed: 0
set: [run.duration=3s, output.video=false, run.checkpoint_interval=null]
confirm: {duration: 10 s}
