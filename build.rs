include!("sim/build.rs");
