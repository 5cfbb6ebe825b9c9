# For every file of the corpus: the command that must reject it (geometry: fast, no simulation; run: the
# problem only shows when the scene is built; study: a study file), the file the message must name, what
# else it must contain (key, line, entity) and the advice it must give (what to do).
# `file` defaults to the entry's own name; DXF problems name the drawing.
design_empty.yaml: {command: geometry, contains: [empty], advice: "needs at least the sections"}
design_comment_only.yaml: {command: geometry, contains: [empty], advice: "needs at least the sections"}
design_binary.yaml: {command: geometry, contains: ["cannot read"], advice: "save it as UTF-8"}
design_list_top.yaml: {command: geometry, contains: ["top level", "not a list"], advice: "must be a mapping"}
design_tab_indent.yaml: {command: geometry, contains: ["line 2", "'\\t'"], advice: "spaces, not tabs"}
design_python_tag.yaml: {command: geometry, contains: ["line 1", "python/object/apply"], advice: "check"}
design_python_name_tag.yaml: {command: geometry, contains: ["line 7", "python/name"], advice: "check"}
design_misspelt_section.yaml: {command: geometry, contains: ["granualr (line 6)"], advice: "did you mean 'granular'"}
design_misspelt_parameter.yaml: {command: geometry, contains: ["part.parameters.widht (line 4)"], advice: "did you mean 'width'"}
design_misspelt_run_key.yaml: {command: geometry, contains: ["run.duraton (line 14)"], advice: "did you mean 'duration'"}
design_unknown_tangential_law.yaml: {command: geometry, contains: ["run.contact.tangential (line 14)", "sticky", "spring"], advice: "is not one of spring"}
design_count_text.yaml: {command: geometry, contains: ["granular.count (line 11)", "'many'"], advice: "write a whole number"}
design_count_fraction.yaml: {command: geometry, contains: ["granular.count (line 11)", "2.5"], advice: "write a whole number"}
design_wrong_unit_kind.yaml: {command: geometry, contains: ["granular.size.diameter (line 10)", "mass"], advice: "a length is expected"}
design_unknown_unit.yaml: {command: geometry, contains: ["run.duration (line 13)", "fortnights"], advice: "write a number"}
design_negative_diameter.yaml: {command: geometry, contains: ["granular.size.diameter (line 10)", "-5 mm"], advice: "must be greater than 0"}
design_zero_width.yaml: {command: geometry, contains: ["part.parameters.width (line 4)", "0 mm"], advice: "must be at least 5 mm"}
design_unknown_material.yaml: {command: geometry, contains: ["granular.material (line 7)", "'maze'"], advice: "did you mean 'maize'"}
design_unknown_wall_material.yaml: {command: geometry, contains: ["granular.wall_material (line 12)", "unobtainium"], advice: "Available: "}
design_unknown_generator.yaml: {command: geometry, contains: ["part.generator (line 2)", "'boxx'"], advice: "did you mean 'box'"}
design_parameter_too_large.yaml: {command: geometry, contains: ["part.parameters.height (line 5)", "50000 mm"], advice: "must be at most"}
design_dt_fraction_range.yaml: {command: geometry, contains: ["run.dt_fraction (line 14)", "got 2"], advice: "must be at most 1"}
design_restitution_range.yaml: {command: geometry, contains: ["granular.overrides.restitution (line 13)", "1.5"], advice: "must be at most 1"}
design_poisson_range.yaml: {command: geometry, contains: ["granular.overrides.poisson_ratio (line 13)", "0.7"], advice: "must be less than 0.5"}
design_transient_too_long.yaml: {command: geometry, contains: ["analysis.transient (line 15)"], advice: "must be shorter than run.duration"}
design_duplicate_key.yaml: {command: geometry, contains: ["run.duration (line 14)", "lines 13 and 14"], advice: "keep one"}
design_generator_and_dxf.yaml: {command: geometry, contains: ["part.dxf (line 6)"], advice: "give either 'generator:' or 'dxf:'"}
design_part_without_kind.yaml: {command: geometry, contains: ["part (line 1)"], advice: "needs 'generator: <name>'"}
design_missing_granular.yaml: {command: geometry, contains: ["granular: section is missing"], advice: "add 'granular:'"}
design_bad_contact_law.yaml: {command: geometry, contains: ["run.contact.normal (line 15)", "'herz'"], advice: "did you mean 'hertz'"}
design_crossing_fill_region.yaml: {command: geometry, contains: ["part.fill_region (line 6)"], advice: "edges must not cross"}
design_gravity_3d.yaml: {command: geometry, contains: ["run.gravity (line 14)"], advice: "must be a list of 2 values"}
design_motion_key_mismatch.yaml: {command: geometry, contains: ["part.bodies.box.speed (line 9)"], advice: "set motion: rotation"}
design_unknown_body.yaml: {command: geometry, contains: ["part.bodies", "'lid'"], advice: "use one of those names"}
design_disk_mass_no_thickness.yaml: {command: geometry, contains: ["run.thickness (line 12)"], advice: "e.g. thickness: 4 mm"}
design_std_too_large.yaml: {command: geometry, contains: ["granular.size.std (line 11)"], advice: "must be less than half the diameter"}
design_release_line_reversed.yaml: {command: geometry, contains: ["part.release_line.xmax (line 6)"], advice: "must be greater than xmin"}
design_bad_name.yaml: {command: geometry, contains: ["name (line 1)", "'my design!'"], advice: "use letters, digits"}
design_bad_domain.yaml: {command: geometry, contains: ["part.domain (line 6)"], advice: "xmin < xmax"}
design_count_and_fill_level.yaml: {command: geometry, contains: ["granular.fill_level (line 12)"], advice: "give only one of count and fill_level"}
design_negative_seed.yaml: {command: geometry, contains: ["run.random_seed (line 14)", "-1"], advice: "must be greater than or equal to 0"}
design_hopper_orifice_wider.yaml: {command: geometry, contains: ["part.parameters", "orifice_width 80 mm"], advice: "reduce orifice_width"}
design_too_many_seeds.yaml: {command: run, contains: ["granular.count", "5000"], advice: "fewer seeds or smaller seeds"}
design_seed_larger_than_box.yaml: {command: run, contains: ["granular.count", "30.00 mm"], advice: "smaller seeds"}
design_alias_bomb.yaml: {command: geometry, contains: ["line 19", "aliases (*name)", "more than 10000 values"], advice: "write the values out"}
design_merge_bomb.yaml: {command: geometry, contains: ["line 19", "merges (<<:)", "more than 10000 values"], advice: "write the values out"}
design_alias_cycle.yaml: {command: geometry, contains: ["line 19", "an alias refers to a value that contains it"], advice: "cannot be used (*name) inside its own value"}
design_deep_nesting.yaml: {command: geometry, contains: ["line 19", "nested deeper than 64 levels"], advice: "check the indentation and the brackets"}
design_deep_mapping.yaml: {command: geometry, contains: ["line 82", "nested deeper than 64 levels"], advice: "check the indentation and the brackets"}
design_huge_integer.yaml: {command: geometry, contains: ["line 12", "a number with 5000 digits"], advice: "no setting needs more than 100 digits"}
design_long_name.yaml: {command: geometry, contains: ["name (line 1)", "300 characters"], advice: "use at most 100"}
design_long_value.yaml: {command: geometry, contains: ["granular.material (line 8)", "… (20000 characters)'"], advice: "Available: "}
design_dxf_missing_file.yaml: {command: geometry, contains: ["part.dxf (line 2)", "no_such_drawing.dxf"], advice: "relative to the design file's folder"}
design_dxf_no_layers.yaml: {command: geometry, contains: ["part.layers (line 1)"], advice: "map drawing layers to bodies"}
design_dxf_bad_units.yaml: {command: geometry, contains: ["part.units (line 3)", "'furlong'"], advice: "is not one of mm, cm, m, in, ft"}
design_dxf_rotation_no_speed.yaml: {command: geometry, contains: ["part.layers.WALLS.speed (line 4)"], advice: "is required for motion: rotation"}
dxf_empty.yaml: {command: geometry, file: dxf_empty.dxf, contains: [empty], advice: "export the drawing again"}
dxf_garbage.yaml: {command: geometry, file: dxf_garbage.dxf, contains: ["not a readable DXF file", "line "], advice: "save it again from your CAD program"}
dxf_utf16.yaml: {command: geometry, file: dxf_utf16.dxf, contains: ["not a readable DXF file"], advice: "save it again from your CAD program"}
dxf_truncated.yaml: {command: geometry, file: dxf_truncated.dxf, contains: ["no entities"], advice: "is it really a DXF file"}
dxf_unmapped_layer.yaml: {command: geometry, file: dxf_unmapped_layer.dxf, contains: ["layer 'WALLS'", "SKETCH"], advice: "check the layer name"}
dxf_text_only.yaml: {command: geometry, file: dxf_text_only.dxf, contains: ["layer 'WALLS'", "no usable geometry"], advice: "draw the part on it"}
dxf_zero_length.yaml: {command: geometry, file: dxf_zero_length.dxf, contains: ["layer 'WALLS'", "no usable geometry"], advice: "draw the part on it"}
dxf_huge_coordinates.yaml: {command: geometry, file: dxf_huge_coordinates.dxf, contains: ["LINE (handle 103)", "layer WALLS"], advice: "check the drawing units"}
dxf_nan_coordinates.yaml: {command: geometry, file: dxf_nan_coordinates.dxf, contains: ["LINE (handle 102)", "nan"], advice: "check the drawing units"}
dxf_self_intersecting.yaml: {command: geometry, file: dxf_self_intersecting.dxf, contains: ["layer WALLS", "crosses itself", "(0 mm, 20 mm)"], advice: "redraw it"}
dxf_unitless.yaml: {command: geometry, file: dxf_unitless.dxf, contains: ["$INSUNITS = 0"], advice: "part.units: mm"}
study_empty.yaml: {command: study, contains: ["study file is empty"], advice: "at least 'design:' and 'vary:'"}
study_unknown_mode.yaml: {command: study, contains: ["vary.mode (line 3)", "'random'"], advice: "is not one of grid, zip, lhs, sobol"}
study_missing_design_key.yaml: {command: study, contains: ["design: is required"], advice: "add 'design:'"}
study_design_not_found.yaml: {command: study, contains: ["design (line 1)", "no_such_design.yaml"], advice: "relative to the study file's folder"}
study_unknown_parameter.yaml: {command: study, contains: ["vary.parameters.part.parameters.widht[0] (line 5)"], advice: "did you mean 'width'"}
study_zero_replicates.yaml: {command: study, contains: ["replicates (line 6)", "got 0"], advice: "greater than or equal to 1"}
study_empty_values.yaml: {command: study, contains: ["vary.parameters.part.parameters.width (line 5)"], advice: "must be a non-empty list"}
study_mixed_units.yaml: {command: study, contains: ["vary.parameters.part.parameters.width (line 5)", "'cm'"], advice: "write every value in one unit"}
study_lhs_no_samples.yaml: {command: study, contains: ["vary.mode (line 3)"], advice: "needs 'samples: N'"}
study_range_reversed.yaml: {command: study, contains: ["vary.parameters.part.parameters.width (line 6)"], advice: "min must be less than max"}
study_misspelt_key.yaml: {command: study, contains: ["replicate (line 6)"], advice: "did you mean 'replicates'"}
study_value_rejected.yaml: {command: study, contains: ["vary.parameters.part.parameters.width[1] (line 5)", "-4 mm"], advice: "must be at least 5 mm"}
study_bad_set.yaml: {command: study, contains: ["set[0] (line 6)"], advice: "write KEY=VALUE"}
study_python_tag.yaml: {command: study, contains: ["line 6", "python/object/apply"], advice: "check"}
study_alias_bomb.yaml: {command: study, contains: ["line 5", "aliases (*name)", "more than 10000 values"], advice: "write the values out"}
# resource bounds and up-front checks (workbench.limits, workbench.config.checks)
design_count_huge.yaml: {command: run, contains: ["granular.count", "of memory", "1e+09 seeds"], advice: "use fewer seeds"}
design_contact_slots_huge.yaml: {command: run, contains: ["run.capacity.contacts_per_particle = 1e+07", "of memory"], advice: "lower run.capacity.contacts_per_particle"}
design_resolution_huge.yaml: {command: geometry, contains: ["output.resolution (line 14)", "100000"], advice: "between 16 and 8192 pixels"}
design_fps_above_dt.yaml: {command: geometry, contains: ["output.fps (line 16)", "run.dt"], advice: "lower output.fps"}
design_fps_above_auto_dt.yaml: {command: run, contains: ["output.fps = 1e+06", "time step"], advice: "lower output.fps"}
design_meter_speed_zero.yaml: {command: geometry, contains: ["part.parameters.speed (line 5)", "is 0"], advice: "give it a speed"}
design_bond_strength_text.yaml: {command: geometry, contains: ["run.bonds.tensile_strength.mean (line 18)", "'strong'"], advice: "write a number (SI) or a number with one of: Pa"}
design_bond_stiffness_pressure.yaml: {command: geometry, contains: ["run.bonds.normal_stiffness (line 16)", "'5 GPa' is a pressure"], advice: "one of: Pa/m"}
design_bond_sd_above_mean.yaml: {command: geometry, contains: ["run.bonds.tensile_strength (line 18)"], advice: "sd must not exceed the mean"}
design_bond_stretch_beyond_skin.yaml: {command: run, contains: ["run.bonds.tensile_strength", "skin"], advice: "raise normal_stiffness or lower the tensile strength"}
design_adhesion_ratio_range.yaml: {command: geometry, contains: ["granular.overrides.adhesion_ratio (line 13)", "-0.5"], advice: "must be at least 0"}
design_bond_pairs_bad.yaml: {command: run, file: bond_pairs_bad.csv, contains: ["run.bonds.pairs_file", "line 2 is '3,three'"], advice: "write two pebble ids a,b"}
design_tool_deeper_than_bin.yaml: {command: geometry, contains: ["wide_blade", "depth 300 mm", "bin_depth 250 mm"], advice: "reduce depth or increase bin_depth"}
design_fluted_too_deep.yaml: {command: geometry, contains: ["flute_depth 14 mm", "deeper than a 50 mm roller allows"], advice: "reduce flute_depth or increase roller_diameter"}
design_fluted_gap_below_granule.yaml: {command: geometry, contains: ["part.parameters.tongue_gap (line 5)", "largest granule (4.9 mm"], advice: "increase tongue_gap"}
design_fluted_unknown_profile.yaml: {command: geometry, contains: ["part.parameters.flute_profile (line 5)", "'involute'"], advice: "is not one of semicircular, rectangular, rounded"}
requirements_unknown_crop.yaml: {command: propose, contains: ["crop (line 2)", "unknown crop 'maze'"], advice: "did you mean 'maize'"}
requirements_impossible_spacing.yaml: {command: propose, contains: ["no cell_wheel within the limits", "167 seeds/s"], advice: "change limits.drive_speed"}
optimise_range_outside_generator.yaml: {command: optimise, contains: ["variables.part.parameters.cell_length (line 4)", "2 mm to 100 mm"], advice: "narrow it"}
