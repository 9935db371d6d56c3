//! The second arm (issue 17): Experiment 1's story on the 6-DOF UR5e of `scenes/ur5e.toml`,
//! with the paper's detected features. Its kinematics against the published DH table are in
//! `kinematics.rs`.

use crate::common;

use dmp_ibvs_control::controller::Controller;

#[test]
fn the_ur5e_starts_blind_switches_once_and_converges_with_detected_features() {
    let mut worst: f64 = 0.0;
    let summary = common::run_observed(common::load("ur5e"), Controller::Switched, &mut |r| {
        worst = worst.max(common::accepted_detection_error(r).unwrap_or(0.0));
    });
    common::assert_blind_start_and_one_switch(&summary);
    assert!(worst <= 1.0, "an accepted detection lies {worst:.2} px off");
    assert!(
        summary.converged,
        "final ‖e_p‖ = {} m",
        summary.final_norms.e_p
    );
    common::assert_v_v_falls_100_fold(&summary.intervals[1], "the UR5e's IBVS interval");
}

/// A URDF visual given as a mesh is drawn from its file (an STL here, resolved against the
/// URDF's folder): the recording holds an Asset3D at the link's visual entity. A mesh in a
/// format the viewer does not read (COLLADA) is named in a WARN under `events/startup`.
#[test]
fn a_urdf_mesh_visual_is_drawn_from_its_file() {
    let temporary = tempfile::tempdir().expect("temp dir");
    let dir = temporary.path();
    std::fs::create_dir_all(dir.join("meshes")).expect("meshes folder");
    std::fs::write(
        dir.join("meshes/flange.stl"),
        "solid flange\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.05 0 0\n\
         vertex 0 0.05 0\nendloop\nendfacet\nendsolid flange\n",
    )
    .expect("STL");
    // A mesh file must exist (the URDF check refuses a missing one), but COLLADA is not drawn.
    std::fs::write(dir.join("meshes/flange.dae"), "<COLLADA/>\n").expect("COLLADA");
    let urdf = std::fs::read_to_string("assets/ur5e.urdf").expect("the UR5e's URDF");
    let cylinder = r#"<geometry><cylinder radius="0.045" length="0.04"/></geometry><material"#;
    assert_eq!(urdf.matches(cylinder).count(), 1, "wrist 3's first visual");
    let urdf = urdf
        .replacen(
            cylinder,
            r#"<geometry><mesh filename="meshes/flange.stl" scale="1 1 2"/></geometry><material"#,
            1,
        )
        .replacen(
            r#"<geometry><cylinder radius="0.0315" length="0.0136"/></geometry><material"#,
            r#"<geometry><mesh filename="meshes/flange.dae"/></geometry><material"#,
            1,
        );
    std::fs::write(dir.join("arm.urdf"), urdf).expect("URDF");
    let mut scene = common::load("ur5e");
    scene.robot.urdf = dir.join("arm.urdf");
    scene.duration = 0.1;
    let rrd = dir.join("mesh.rrd");
    common::record(scene, &rrd);
    let (_, components) = common::entity_paths(&rrd);
    assert!(
        components
            .iter()
            .any(|c| c.starts_with("world/robot/wrist_3_link/visual_0:Asset3D")),
        "no mesh drawn: {:?}",
        components
            .iter()
            .filter(|c| c.starts_with("world/robot/wrist_3_link"))
            .collect::<Vec<_>>()
    );
    assert!(
        !components
            .iter()
            .any(|c| c.starts_with("world/robot/wrist_3_link/visual_1:Asset3D")),
        "the COLLADA mesh is not drawn"
    );
}
