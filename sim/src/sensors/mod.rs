//! Measurement chains of the study's sensors, used unless a scenario is `ideal`: each
//! takes the simulation's true quantity and gives what the robot's log held.

pub mod force_torque;
pub mod joint_effort;
pub mod mouth_camera;
pub mod room;
