//! The native libraries that `make setup` installs load and compute, with no library path set:
//! libtorch (through tch) and libmujoco (through mujoco-rs). A failure here means setup or the
//! rpaths from `pipeline/build.rs` are broken, not the learners or the envs.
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
