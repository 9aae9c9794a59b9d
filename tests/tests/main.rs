//! End-to-end validation of granmix: contact laws against theory, the whole engine against
//! conservation laws, thread-count independence and LIGGGHTS reference figures.

mod analyze_run;
mod bad_input_fields;
mod blade_strike_liggghts;
mod checkpoint_resume;
mod cohesive_blade_spin;
mod conservation_energy;
mod determinism_threads;
mod discharge;
mod ensemble_guard;
mod gap_dataset;
mod golden_contact_law;
mod mixer_stirred;
mod neighbor_history;
mod output_vtk;
mod positions_fill;
mod quirk_wall_rolling;
mod reference_settle_liggghts;
mod reference_stir_liggghts;
mod run_directory;
mod run_scenario;
mod scenario_effects;
mod scenario_files;
mod settled_bed;
mod study_files;
mod study_findings;
mod study_invariance;
mod timestep_limit;
mod validation_air_drag;
mod validation_cohesion;
mod validation_incline;
mod validation_mesh_wall;
mod validation_restitution;
mod validation_rolling;
