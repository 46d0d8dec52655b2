//! The native libraries that `make setup` installs load and compute, with no library path set:
//! libtorch (through tch) and libmujoco (through mujoco-rs). A failure here means setup or the
//! rpaths from `pipeline/build.rs` are broken, not the learners or the envs. Setup run again
//! leaves the installed libraries alone.
use mujoco_rs::prelude::*;

#[test]
fn libtorch_computes_a_matrix_product() {
    let a = tch::Tensor::from_slice(&[1.0f32, 2.0, 3.0, 4.0]).reshape([2, 2]);
    let b = a.matmul(&a);
    let got: Vec<f32> = Vec::try_from(b.reshape([-1])).expect("tensor to vec");
    assert_eq!(got, vec![7.0, 10.0, 15.0, 22.0]);
}

#[test]
fn libmujoco_drops_a_free_sphere_under_gravity() {
    let xml = r#"<mujoco><option timestep="0.01"/><worldbody>
        <body pos="0 0 10"><freejoint/><geom type="sphere" size="0.1" mass="1"/></body>
        </worldbody></mujoco>"#;
    let model = MjModel::from_xml_string(xml).expect("model from xml");
    let mut data = model.make_data();
    for _ in 0..100 {
        data.step();
    }
    // One second of free fall from 10 m: z ≈ 10 − g/2 ≈ 5.1 (semi-implicit Euler lands close).
    let z = data.qpos()[2];
    assert!((z - (10.0 - 0.5 * 9.81)).abs() < 0.1, "z = {z}");
}

#[test]
fn setup_run_again_leaves_the_installed_libraries_alone() {
    use std::os::unix::fs::MetadataExt;
    // A training that has libmujoco mapped dies by SIGSEGV if setup writes over the file, so a
    // second `make setup` must keep the very same file (inode and modification time).
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let lib = root.join(".deps/mujoco/libmujoco.so.3.17.0");
    let link = root.join(".deps/libtorch");
    let before = (std::fs::metadata(&lib).unwrap(), std::fs::symlink_metadata(&link).unwrap());
    let out = std::process::Command::new("bash")
        .arg(root.join("scripts/setup.sh"))
        .env("SLURM_SETUP", "0")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let after = (std::fs::metadata(&lib).unwrap(), std::fs::symlink_metadata(&link).unwrap());
    assert_eq!(
        (before.0.ino(), before.0.mtime_nsec()),
        (after.0.ino(), after.0.mtime_nsec()),
        "libmujoco rewritten"
    );
    assert_eq!(
        (before.1.ino(), before.1.mtime_nsec()),
        (after.1.ino(), after.1.mtime_nsec()),
        "libtorch link remade"
    );
}
