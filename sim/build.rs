// Bakes the project-local MuJoCo folder into every binary's run path, so `cargo run`
// and `cargo test` find `libmujoco.so.3.17.0` without anyone exporting LD_LIBRARY_PATH.
// The root package's build script includes this file.

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    match std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(dir) => {
            if !std::path::Path::new(&dir).join("libmujoco.so").exists() {
                println!("cargo::error=MuJoCo 3.17.0 is missing from {dir}: run `make setup` (scripts/setup-mujoco.sh) first");
            }
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
        Err(_) => {
            println!("cargo::error=MUJOCO_DYNAMIC_LINK_DIR is not set: build from the project root, where .cargo/config.toml sets it")
        }
    }
}
