# How does the tine's draft move with working depth and forward speed? 3 depths x 3 speeds = 9 runs over one
# soil bin: depth and speed leave the bin as it is, so it is settled (and cached) once and every run reuses it.
# Run with: workbench study designs/soil/depth_speed.yaml
# 0.5 s at 0.75 m/s takes the tine 375 mm into the 500 mm bin, short of the soil it pushes against the end
# wall; at 0.25 m/s the steady window after the 0.2 s transient covers 75 mm of travel, a few grain sizes,
# so the draft of the slow runs is the less certain (see each run's draft_sd).
name: tine_depth_speed
description: narrow tine in clay loam (drier), working depth 40-80 mm against forward speed 0.25-0.75 m/s
design: tine_opener.yaml
vary:
  mode: grid
  parameters:
    part.parameters.depth: [40 mm, 60 mm, 80 mm]
    part.parameters.speed: [0.25 m/s, 0.5 m/s, 0.75 m/s]
replicates: 1
set: [run.duration=0.5s, analysis.transient=0.2s, output.video=false]
metrics: [draft, draft_sd, specific_draft, draft_power, disturbed_area, steps]
