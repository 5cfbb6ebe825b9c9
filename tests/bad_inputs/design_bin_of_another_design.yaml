# a wide blade over a 150 x 80 mm bin of sandy loam, given the state file of another design's bin
part:
  generator: wide_blade
  parameters:
    rake_angle: 45 deg
    depth: 30 mm
    blade_length: 80 mm
    thickness: 8 mm
    speed: 0.5 m/s
    bin_length: 150 mm
    bin_depth: 80 mm
  bodies:
    bin: {material: steel}
granular:
  material: sandy_loam
  shape: disk
  size: {diameter: 8 mm, std: 0.8 mm}
  initial_state: design_bin_of_another_design.npz
run:
  duration: 0.05 s
analysis:
  transient: 0.01 s
output:
  video: false
