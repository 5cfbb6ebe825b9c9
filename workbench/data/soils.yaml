# Soil materials of the material library (loaded with materials.yaml by workbench.materials; the same
# format: see the note at the top of materials.yaml). Their pairs with the wall materials of materials.yaml
# are listed here. Write exponents with a sign (2.0e+4, not 2.0e4).
materials:
  # ---- soils (role seed: the granular material of a run) ----------------------------------------------
  # DEM soil particles are coarse-grained stand-ins for the soil, far larger than its grains (Ucgul et al.
  # used spheres of 10 mm radius, as quoted in the review of Agriculture 2022, 12(9) 1421), so `size` is a
  # workbench choice that keeps a 0.6 m bin near 1000 disks. 2D: the disks are the section of spheres
  # (run.mass_model: sphere, each disk weighs a sphere of its diameter) or of cylinders run.thickness deep
  # (mass_model: disk); either way a 3D calibration's friction and rolling friction are used as they are and
  # still need a 2D check (shear box or heap), and a bed's bulk density is its solid AREA fraction x
  # density (workbench.soil_bin), which for disks lies near 0.80-0.86 x density, not the 3D 0.5-0.6.
  # The entries carry no cohesion: a cohesive run picks the Luding law (run.contact.normal: luding) and sets
  # unloading_ratio and adhesion_ratio in granular.overrides, calibrated against a shear test with the
  # shear box (docs/soil_calibration.md); the clay loams differ in friction, rolling friction, restitution.
  # stiffness: 1e4 N/m gives an 8 mm disk (sphere mass 0.70 g) a collision time of 0.59 ms (dt ~ 12 us at
  # t_c/50; ~7 us for the smallest disks of std 0.8 mm) and overlaps of about 2 % of the radius when a tool
  # hits it at 0.5 m/s; force chains under a 0.12 m bed stay well below the 5 % a state file may hold.
  sandy_loam:
    role: seed
    density: 2600.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.3
    stiffness: 1.0e+4
    restitution: 0.5
    friction: 0.442
    rolling_friction: 0.14
    angle_of_repose_deg: 29.0
    size: {diameter: 8.0e-3, std: 0.8e-3}
    shape: disk
    literature:
      youngs_modulus: 1.3e+8   # E = 2 G (1 + nu) from G = 5e7 Pa, nu = 0.3 (source of density)
    source:
      density: "soil particle density 2600 kg/m^3, Table 2 of 'Study on the Interaction between Soil and the Five-Claw Combination of a Mole Using the Discrete Element Method', Applied Bionics and Biomechanics 2018, article 7854052"
      youngs_modulus: "working value for dt; the same Table 2 gives a soil shear modulus of 5e7 Pa (E about 1.3e8 Pa with nu 0.3)"
      poisson_ratio: "0.3, same Table 2"
      stiffness: "workbench choice for dt (see the note above the soils)"
      restitution: "typical DEM value (a JKR calibration of a black soil gives 0.51: Sustainability 2025, 17(18) 8126)"
      friction: "soil-soil static friction 0.442 calibrated to the angle of repose of a sandy soil (Inner Mongolia desert), Scientific Reports 2025, doi:10.1038/s41598-025-02019-6: a sandy soil, the nearest cohesionless calibration found, not a sandy loam; a 3D value, not checked in 2D"
      rolling_friction: "soil-soil rolling friction 0.140, same source"
      angle_of_repose_deg: "macro target: a sandy loam's DEM angle of repose 29.0 deg, within 1.7 % of its lifting-cylinder test (Computers and Electronics in Agriculture, doi:10.1016/j.compag.2018.12.052); this entry is not yet calibrated to it in 2D"
      size: "workbench choice (see the note above the soils)"
      shape: "disks"

  clay_loam_dry:
    role: seed
    density: 2600.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.3
    stiffness: 1.0e+4
    restitution: 0.6
    friction: 0.57
    rolling_friction: 0.16
    angle_of_repose_deg: 30.8
    size: {diameter: 8.0e-3, std: 0.8e-3}
    shape: disk
    literature:
      youngs_modulus: 1.3e+8
    source:
      density: "2600 kg/m^3, Table 2 of Applied Bionics and Biomechanics 2018, article 7854052 (as sandy_loam)"
      youngs_modulus: "working value for dt (as sandy_loam)"
      poisson_ratio: "0.3, same Table 2"
      stiffness: "workbench choice for dt (see the note above the soils)"
      restitution: "soil-soil restitution 0.6, same Table 2"
      friction: "soil-soil friction 0.57, same Table 2 (a soil DEM set with a cohesion energy density of 5000 J/m^3, which is not modelled here): no clay-loam set with its moisture stated was found, so this is the drier, less frictional stand-in"
      rolling_friction: "soil-soil rolling friction 0.16, same Table 2"
      angle_of_repose_deg: "macro target: a cohesive soil's angle of repose at its lowest moisture, 30.83 deg (rising to 37.13 deg at its highest), Wei et al., PLOS ONE 2026, doi:10.1371/journal.pone.0340462; not yet calibrated to it in 2D"
      size: "workbench choice (see the note above the soils)"
      shape: "disks"

  clay_loam_moist:
    role: seed
    density: 2600.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.3
    stiffness: 1.0e+4
    restitution: 0.4
    friction: 0.6
    rolling_friction: 0.358
    angle_of_repose_deg: 37.1
    size: {diameter: 8.0e-3, std: 0.8e-3}
    shape: disk
    literature:
      youngs_modulus: 1.3e+8
    source:
      density: "2600 kg/m^3 as clay_loam_dry (the water's mass is not added)"
      youngs_modulus: "working value for dt (as sandy_loam)"
      poisson_ratio: "typical DEM value for soil (0.3 as clay_loam_dry)"
      stiffness: "workbench choice for dt (see the note above the soils)"
      restitution: "typical DEM value: moist soil rebounds less than dry"
      friction: "interparticle static friction 0.6 of a yellow cinnamon soil calibrated over moisture contents (Hertz-Mindlin no slip), Agriculture 2025, 15(13) 1365, doi:10.3390/agriculture15131365; its texture class is not stated in what was read: the moister, more frictional stand-in for a clay loam"
      rolling_friction: "interparticle rolling friction 0.358, same source"
      angle_of_repose_deg: "macro target: the cohesive soil of Wei et al. (PLOS ONE 2026) at its highest moisture, 37.13 deg; not yet calibrated to it in 2D"
      size: "workbench choice (see the note above the soils)"
      shape: "disks"

pairs:
  - between: [sandy_loam, sandy_loam]
    restitution: 0.5
    friction: 0.442
    rolling_friction: 0.14
    source: "as the sandy_loam entry (Scientific Reports 2025, doi:10.1038/s41598-025-02019-6)"
  - between: [sandy_loam, steel_65mn]
    restitution: 0.5
    friction: 0.305
    rolling_friction: 0.05
    source: "soil-steel static friction 0.305, Scientific Reports 2025, doi:10.1038/s41598-025-02019-6; restitution and rolling friction typical DEM values"
  - between: [sandy_loam, steel]
    restitution: 0.5
    friction: 0.305
    rolling_friction: 0.05
    source: "as sandy_loam on steel_65mn"
  - between: [clay_loam_dry, clay_loam_dry]
    restitution: 0.6
    friction: 0.57
    rolling_friction: 0.16
    source: "Table 2 of Applied Bionics and Biomechanics 2018, article 7854052 (as the clay_loam_dry entry)"
  - between: [clay_loam_dry, steel_65mn]
    restitution: 0.6
    friction: 0.5
    rolling_friction: 0.05
    source: "soil-steel restitution 0.6, friction 0.5, rolling friction 0.05: same Table 2"
  - between: [clay_loam_dry, steel]
    restitution: 0.6
    friction: 0.5
    rolling_friction: 0.05
    source: "as clay_loam_dry on steel_65mn"
  - between: [clay_loam_moist, clay_loam_moist]
    restitution: 0.4
    friction: 0.6
    rolling_friction: 0.358
    source: "as the clay_loam_moist entry (Agriculture 2025, 15(13) 1365)"
  - between: [clay_loam_moist, steel_65mn]
    restitution: 0.4
    friction: 0.69
    rolling_friction: 0.05
    source: "soil-65Mn static friction 0.69, Agriculture 2025, 15(13) 1365; restitution and rolling friction typical DEM values"
  - between: [clay_loam_moist, steel]
    restitution: 0.4
    friction: 0.69
    rolling_friction: 0.05
    source: "as clay_loam_moist on steel_65mn"
