# Material library for seed-meter and soil DEM runs (SI units throughout).
#
# Each material gives the inputs of kernels.scene.MaterialSpec:
#   density (kg/m^3), youngs_modulus (Pa, Hertz-Mindlin), poisson_ratio, stiffness (N/m, linear and
#   hysteretic normal laws), restitution, friction (sliding), rolling_friction (coefficient mu_r),
#   damage_force (N, seeds only: peak contact force above which a seed counts as damaged)
# plus metadata that is not part of MaterialSpec: role, damage_energy (J), literature values that the
# working value departs from, the angle of repose a preset was calibrated against, and `source:` notes.
#
# About the numbers:
# * youngs_modulus is the DEM WORKING value. Real kernels are ~1e8-1e9 Pa; DEM users routinely reduce E
#   by one to two orders of magnitude because the collision time (and with it dt) scales with E^-2/5 for
#   Hertz contacts, and bulk flow is insensitive to E once overlaps stay below ~1 % of the radius. The
#   unreduced value is kept under `literature:`. Walls keep their real E: the pair's effective modulus is
#   dominated by the softer seed anyway.
# * stiffness (linear law) is chosen soft enough for a practical dt: k = 1e4-5e4 N/m gives, for a 0.3 g
#   maize kernel, a collision time pi*sqrt(m_eff/k) of about 0.2-0.4 ms, i.e. dt ~ 5-8 us at t_c/50, with
#   peak overlaps of a few percent of the radius at seed-meter impact speeds (< 2 m/s). Walls are stiffer
#   than seeds so that a seed-wall contact is governed by the seed spring.
# * damage thresholds are orders of magnitude for a mechanical-damage screen (static kernel rupture
#   forces lie in the ~50-300 N range; impact damage starts around 1e-2 J for dry maize); calibrate them
#   against your own seed lot before drawing conclusions.
# Write exponents with a sign (2.0e+4, not 2.0e4): YAML 1.1 (PyYAML) reads 2.0e4 as a string.
# Citations are given only where we are confident of them; everything else is labelled honestly as a
# typical DEM value.

materials:
  maize:
    role: seed
    density: 1197.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.4
    stiffness: 2.0e+4
    restitution: 0.45
    friction: 0.35
    rolling_friction: 0.035
    damage_force: 150.0
    damage_energy: 1.0e-2
    angle_of_repose_deg: 27.8   # target of the maize preset's calibration (bulk angle of repose)
    literature:
      youngs_modulus: 1.0e+8     # 1e8-Pa-class values are common in EDEM maize calibration papers
    source:
      density: "within the range of kernel (particle) densities compiled by Boac, Casada, Maghirang and Harner, 2010, Transactions of the ASABE 53(4)"
      youngs_modulus: "typical DEM working value (literature ~1e8 Pa reduced 10x for dt); see Coetzee, 2017, Powder Technology 310 (review of DEM calibration) on softening"
      poisson_ratio: "typical DEM value"
      restitution: "typical DEM value (seed-seed defaults are set in the pair table)"
      friction: "typical DEM value"
      rolling_friction: "2D calibration (disks, constant rolling law) to the 27.8 deg angle-of-repose target: fixed-base pour of workbench.validate.repose, see docs/validation.md; was 0.05 (typical DEM value)"
      damage_force: "order of magnitude of static kernel rupture forces; calibrate"
      angle_of_repose_deg: "preset calibration target of this workbench"

  soybean:
    role: seed
    density: 1200.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.4
    stiffness: 2.0e+4
    restitution: 0.55
    friction: 0.3
    rolling_friction: 0.02      # nearly round seeds roll easily
    damage_force: 100.0
    damage_energy: 8.0e-3
    literature:
      youngs_modulus: 1.0e+8
    source:
      density: "within the range compiled by Boac, Casada, Maghirang and Harner, 2010, Transactions of the ASABE 53(4)"
      youngs_modulus: "typical DEM working value (reduced for dt)"
      poisson_ratio: "typical DEM value"
      restitution: "typical DEM value"
      friction: "typical DEM value"
      rolling_friction: "typical DEM value"
      damage_force: "order of magnitude; calibrate (soybean seed coats crack at lower loads than maize)"

  wheat:
    role: seed
    density: 1380.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.3
    stiffness: 1.5e+4
    restitution: 0.4
    friction: 0.4
    rolling_friction: 0.05
    damage_force: 60.0
    damage_energy: 5.0e-3
    literature:
      youngs_modulus: 1.0e+8
    source:
      density: "within the range compiled by Boac, Casada, Maghirang and Harner, 2010, Transactions of the ASABE 53(4)"
      youngs_modulus: "typical DEM working value (reduced for dt)"
      poisson_ratio: "typical DEM value"
      restitution: "typical DEM value"
      friction: "typical DEM value"
      rolling_friction: "typical DEM value"
      damage_force: "order of magnitude; calibrate"

  rice:
    role: seed
    density: 1250.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.3
    stiffness: 1.0e+4
    restitution: 0.4
    friction: 0.45
    rolling_friction: 0.06      # slender grains resist rolling
    damage_force: 40.0
    damage_energy: 3.0e-3
    literature:
      youngs_modulus: 1.0e+8
    source:
      density: "typical DEM value (paddy/brown rice kernel densities ~1200-1350 kg/m^3)"
      youngs_modulus: "typical DEM working value (reduced for dt)"
      poisson_ratio: "typical DEM value"
      restitution: "typical DEM value"
      friction: "typical DEM value"
      rolling_friction: "typical DEM value"
      damage_force: "order of magnitude; calibrate"

  # ---- granular fertilisers (role seed: the granular material of a run) --------------------------------
  # Fertiliser granules are small (2-4 mm) and heavy for their size, so the stiffness is lower than the
  # seeds' (k = 2e3 N/m gives a 3.5 mm NPK granule a collision time of about 0.35 ms, dt ~ 7 us at t_c/50;
  # overlaps stay below 1 % of the radius under a 100 mm column of granules). `size` and `shape` are the
  # granular section a design should use for the material (a design still writes its own).
  urea:
    role: seed
    density: 1325.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.25
    stiffness: 2.0e+3
    restitution: 0.4
    friction: 0.35
    rolling_friction: 0.05
    damage_force: 15.0
    damage_energy: 1.0e-3
    size: {diameter: 2.53e-3, std: 0.44e-3}
    shape: disk
    literature:
      youngs_modulus: 6.32e+7
    source:
      density: "granular urea (46-0-0), gas pycnometer: Cousins, Roberge and Tabil, 2021, 'Measuring the physical properties of granular fertilizer in relation to flow', 5th CIGR International Conference / CSBE-SCGAB AGM, Quebec City"
      size: "same source: sieve analysis, mean diameter 2.53 mm, sd 0.44 mm (prilled urea is finer, ~1-2.4 mm)"
      shape: "same source: circularity 1.15 +- 0.05, i.e. nearly round: disks"
      youngs_modulus: "working value; the measured 6.32e7 Pa (confined compression, same source) reduced for dt"
      poisson_ratio: "typical DEM value for fertiliser granules"
      stiffness: "workbench choice for dt (see the note above the fertilisers)"
      restitution: "typical DEM value (Cousins et al. 2021 measured urea-urea restitution by drop tests; calibrate to it)"
      friction: "typical DEM value"
      rolling_friction: "typical DEM value for round granules"
      damage_force: "order of magnitude of the crushing strength of 2-4 mm granules (tens of N); calibrate"

  npk_compound:
    role: seed
    density: 1800.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.25
    stiffness: 2.0e+3
    restitution: 0.323
    friction: 0.381
    rolling_friction: 0.173
    damage_force: 25.0
    damage_energy: 2.0e-3
    size: {diameter: 3.5e-3, std: 0.35e-3}
    shape: disk
    literature:
      youngs_modulus: 1.0e+8
    source:
      density: "typical particle density of granulated compound (NPK 15-15-15) fertiliser, 1.6-1.9 g/cm^3"
      size: "typical granulated compound fertiliser, 2-4.75 mm granules"
      shape: "drum-granulated compound granules are near-spherical: disks"
      youngs_modulus: "typical DEM working value (literature ~1e8 Pa reduced for dt)"
      poisson_ratio: "typical DEM value"
      stiffness: "workbench choice for dt (see the note above the fertilisers)"
      restitution: "fertiliser-fertiliser value calibrated by Lei, Wu, Deng, Li, Liu, Guo, Li, Zhu and Yang, 2023, Agriculture 13(9) 1704 (angle of repose and row-consistency bench tests)"
      friction: "fertiliser-fertiliser static friction, Lei et al., 2023, Agriculture 13(9) 1704"
      rolling_friction: "fertiliser-fertiliser rolling friction, Lei et al., 2023, Agriculture 13(9) 1704 (a 3D value; in 2D it sets the disks' rolling resistance, not calibrated to a 2D heap here)"
      damage_force: "order of magnitude of the crushing strength of 3-4 mm compound granules (tens of N); calibrate"

  potassium_chloride:
    role: seed
    density: 1984.0
    youngs_modulus: 1.0e+7
    poisson_ratio: 0.25
    stiffness: 2.0e+3
    restitution: 0.35
    friction: 0.45
    rolling_friction: 0.1
    damage_force: 12.0
    damage_energy: 1.0e-3
    size: {length: 3.4e-3, width: 2.6e-3, std_length: 0.4e-3, std_width: 0.3e-3}
    shape: soybean
    literature:
      youngs_modulus: 1.0e+8
    source:
      density: "crystal density of KCl, 1.984 g/cm^3 (CRC Handbook of Chemistry and Physics)"
      size: "typical granular (compacted and crushed) muriate of potash, 2-4 mm pieces"
      shape: "compacted KCl granules are angular and elongated: a 3-pebble clump (template soybean) stands for them; trace an outline for a calibrated shape"
      youngs_modulus: "typical DEM working value (reduced for dt)"
      poisson_ratio: "typical DEM value"
      stiffness: "workbench choice for dt (see the note above the fertilisers)"
      restitution: "typical DEM value (brittle crystals rebound less than round granules)"
      friction: "typical DEM value (angular crystals: higher than round granules)"
      rolling_friction: "typical DEM value; a clump's shape adds its own resistance to rolling"
      damage_force: "order of magnitude (brittle compacted granules crush at lower forces than compound granules); calibrate"

  steel:
    role: wall
    density: 7850.0
    youngs_modulus: 2.0e+11
    poisson_ratio: 0.3
    stiffness: 5.0e+4
    restitution: 0.6
    friction: 0.3
    rolling_friction: 0.02
    source:
      density: "engineering handbook value for carbon steel"
      youngs_modulus: "engineering handbook value for carbon steel"
      poisson_ratio: "engineering handbook value for carbon steel"
      stiffness: "workbench choice: soft enough for practical dt, stiffer than the seeds"
      restitution: "typical DEM value (pair table overrides per seed)"
      friction: "typical DEM value (pair table overrides per seed)"

  steel_65mn:
    role: wall
    density: 7820.0
    youngs_modulus: 2.05e+11
    poisson_ratio: 0.3
    stiffness: 5.0e+4
    restitution: 0.6
    friction: 0.5
    rolling_friction: 0.05
    source:
      density: "steel density 7820 kg/m^3, Table 2 of Applied Bionics and Biomechanics 2018, article 7854052"
      youngs_modulus: "E = 2 G (1 + nu) from the steel shear modulus 7.9e10 Pa and nu 0.3 of the same Table 2"
      poisson_ratio: "0.3, same Table 2"
      stiffness: "workbench choice: soft enough for practical dt, stiffer than the soils"
      restitution: "soil-steel restitution 0.6, same Table 2 (pair table overrides per soil)"
      friction: "soil-steel friction 0.5, same Table 2 (pair table overrides per soil)"
      rolling_friction: "soil-steel rolling friction 0.05, same Table 2"

  abs:
    role: wall
    density: 1060.0
    youngs_modulus: 2.2e+9
    poisson_ratio: 0.35
    stiffness: 4.0e+4
    restitution: 0.5
    friction: 0.4
    rolling_friction: 0.03
    source:
      density: "typical datasheet value for ABS plastic"
      youngs_modulus: "typical datasheet value for ABS plastic"
      poisson_ratio: "typical datasheet value for ABS plastic"
      stiffness: "workbench choice: soft enough for practical dt"
      restitution: "typical DEM value"
      friction: "typical DEM value"

  rubber:
    role: wall
    density: 1100.0
    youngs_modulus: 5.0e+6
    poisson_ratio: 0.47
    stiffness: 1.0e+4
    restitution: 0.3
    friction: 0.7
    rolling_friction: 0.05
    source:
      density: "typical value for natural/synthetic rubber"
      youngs_modulus: "typical DEM value for soft rubber (brushes, belts, seed-tube liners)"
      poisson_ratio: "typical value (nearly incompressible)"
      stiffness: "workbench choice: as soft as the seeds"
      restitution: "typical DEM value (rubber absorbs impacts)"
      friction: "typical DEM value"

# Pair values override the mixed value the engine would otherwise form from the two materials.
# Order of `between` does not matter. Omit a key to keep the mixed value.
pairs:
  - between: [maize, maize]
    restitution: 0.4
    friction: 0.35
    rolling_friction: 0.035
    source: "typical DEM values for maize-maize contacts; rolling_friction is the 2D calibration to the 27.8 deg angle-of-repose target (workbench.validate.repose, docs/validation.md)"
  - between: [maize, steel]
    restitution: 0.55
    friction: 0.35
    rolling_friction: 0.04
    source: "typical DEM values for maize on steel (e 0.5-0.6, mu 0.3-0.4)"
  - between: [maize, abs]
    restitution: 0.5
    friction: 0.4
    rolling_friction: 0.04
    source: "typical DEM values for maize on plastic"
  - between: [maize, rubber]
    restitution: 0.3
    friction: 0.6
    rolling_friction: 0.06
    source: "typical DEM values for maize on rubber"
  - between: [soybean, soybean]
    restitution: 0.5
    friction: 0.3
    rolling_friction: 0.02
    source: "typical DEM values"
  - between: [soybean, steel]
    restitution: 0.6
    friction: 0.3
    rolling_friction: 0.02
    source: "typical DEM values"
  - between: [soybean, abs]
    restitution: 0.55
    friction: 0.35
    rolling_friction: 0.02
    source: "typical DEM values"
  - between: [wheat, wheat]
    restitution: 0.4
    friction: 0.4
    rolling_friction: 0.05
    source: "typical DEM values"
  - between: [wheat, steel]
    restitution: 0.45
    friction: 0.35
    rolling_friction: 0.04
    source: "typical DEM values"
  - between: [rice, rice]
    restitution: 0.4
    friction: 0.45
    rolling_friction: 0.06
    source: "typical DEM values"
  - between: [rice, steel]
    restitution: 0.45
    friction: 0.4
    rolling_friction: 0.05
    source: "typical DEM values"
  - between: [urea, urea]
    restitution: 0.4
    friction: 0.35
    rolling_friction: 0.05
    source: "typical DEM values for granular urea"
  - between: [urea, steel]
    restitution: 0.5
    friction: 0.3
    rolling_friction: 0.05
    source: "typical DEM values for fertiliser granules on steel"
  - between: [npk_compound, npk_compound]
    restitution: 0.323
    friction: 0.381
    rolling_friction: 0.173
    source: "fertiliser-fertiliser set calibrated by Lei et al., 2023, Agriculture 13(9) 1704"
  - between: [npk_compound, steel]
    restitution: 0.5
    friction: 0.35
    rolling_friction: 0.05
    source: "typical DEM values for fertiliser granules on steel"
  - between: [potassium_chloride, potassium_chloride]
    restitution: 0.35
    friction: 0.45
    rolling_friction: 0.1
    source: "typical DEM values for angular crystals"
  - between: [potassium_chloride, steel]
    restitution: 0.45
    friction: 0.4
    rolling_friction: 0.05
    source: "typical DEM values for fertiliser granules on steel"
