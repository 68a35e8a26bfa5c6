//! Integration tests, one module per stage of the pipeline.

mod architecture;
mod cli;
mod design;
mod gait_design;
mod generated_code;
mod ground;
mod ground_cli;
mod hybrid;
mod hzd;
mod impact;
mod mechanics;
mod model_files;
mod mujoco;
mod other_robots;
mod passive;
mod robustness;
mod urdf;
mod variational;
mod walk;
