//! A URDF is checked at load as a scene is (issue 26): the shipped UR5e edited one value at a
//! time, as a new user would, is refused with the file, the element and its line; the axes of
//! an accepted URDF are normalised.

use dmp_ibvs::scene;

/// The shipped UR5e scene with `edit` applied to its URDF, loaded; the error's text, or None.
fn load_edited(edit: impl Fn(&str) -> String) -> (tempfile::TempDir, Result<scene::Scene, String>) {
    let dir = tempfile::tempdir().expect("scratch");
    let urdf = std::fs::read_to_string("assets/ur5e.urdf").expect("urdf");
    let edited = edit(&urdf);
    assert_ne!(edited, urdf, "the edit changed nothing");
    std::fs::write(dir.path().join("arm.urdf"), edited).expect("write urdf");
    let scenes = std::fs::canonicalize("scenes").expect("scenes");
    let text = std::fs::read_to_string("scenes/ur5e.toml")
        .expect("scene")
        .replace("\"../assets/ur5e.urdf\"", "\"arm.urdf\"")
        .replace("\"../", &format!("\"{}/../", scenes.display()));
    let file = dir.path().join("scene.toml");
    std::fs::write(&file, text).expect("write scene");
    let loaded = scene::load(&file).map_err(|e| e.to_string());
    (dir, loaded)
}

/// The edit is refused; the message names the scene's key, the URDF, `element` and `problem`,
/// and the line of the element's opening tag.
fn assert_refused(edit: impl Fn(&str) -> String, element: &str, line: usize, problem: &str) {
    let (dir, loaded) = load_edited(edit);
    let message = loaded.expect_err("refused");
    let urdf = dir.path().join("arm.urdf").display().to_string();
    let expected = format!("{urdf}: line {line}: {element}: ");
    assert!(message.contains("key `robot.urdf`"), "{message}");
    assert!(
        message.contains(&expected),
        "wanted `{expected}` in: {message}"
    );
    assert!(
        message.contains(problem),
        "wanted `{problem}` in: {message}"
    );
}

/// The 1-based line of the first line of the shipped URDF that contains `text`.
fn line_with(text: &str) -> usize {
    let urdf = std::fs::read_to_string("assets/ur5e.urdf").expect("urdf");
    1 + urdf.lines().position(|l| l.contains(text)).expect(text)
}

#[test]
fn the_issues_poisoned_urdfs_are_refused_with_their_element() {
    let base = line_with("<link name=\"base_link\"");
    let shoulder = line_with("<link name=\"shoulder_link\"");
    let lift = line_with("<joint name=\"shoulder_lift_joint\"");
    let pan = line_with("<joint name=\"shoulder_pan_joint\"");
    assert_refused(
        |u| {
            u.replacen(
                "<inertial><origin xyz=\"0 0 0\"",
                "<inertial><origin xyz=\"NaN 0 0\"",
                1,
            )
        },
        "link `base_link`",
        base,
        "<inertial> origin xyz has the non-finite value NaN",
    );
    assert_refused(
        |u| u.replacen("ixx=\"0.0070021\"", "ixx=\"-0.0070021\"", 1),
        "link `shoulder_link`",
        shoulder,
        "is not positive definite",
    );
    assert_refused(
        |u| {
            u.replacen(
                "<origin xyz=\"0 0 0.1625\" rpy=\"1.5707963267948966 0 0\"/>",
                "<origin xyz=\"0 0 0.1625\" rpy=\"1e300 0 0\"/>",
                1,
            )
        },
        "joint `shoulder_lift_joint`",
        lift,
        "the <origin> rpy has 1e300, beyond ±1e9 (the physics runs in f32)",
    );
    assert_refused(
        |u| {
            u.replacen(
                "<origin xyz=\"0 0 0.1625\" rpy=\"1.5707963267948966 0 0\"/>",
                "<origin xyz=\"0 0 0.1625\" rpy=\"1e5 0 0\"/>",
                1,
            )
        },
        "joint `shoulder_lift_joint`",
        lift,
        "rpy has 1e5 rad, beyond ±1000 rad",
    );
    assert_refused(
        |u| u.replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>", 1),
        "joint `shoulder_pan_joint`",
        pan,
        "too short to give a direction",
    );
    assert_refused(
        |u| u.replacen("<mass value=\"3.761\"/>", "<mass value=\"-3.761\"/>", 1),
        "link `shoulder_link`",
        shoulder,
        "the mass is -3.761 kg",
    );
    let end = line_with("</robot>");
    assert_refused(
        |u| u.replacen("</robot>", "  <link name=\"shoulder_link\"/>\n</robot>", 1),
        "link `shoulder_link`",
        end,
        "is defined more than once",
    );
}

#[test]
fn unphysical_inertia_a_missing_mesh_and_a_broken_tree_are_refused() {
    let shoulder = line_with("<link name=\"shoulder_link\"");
    assert_refused(
        |u| u.replacen("<mass value=\"3.761\"/>", "<mass value=\"1e300\"/>", 1),
        "link `shoulder_link`",
        shoulder,
        "the mass has 1e300, beyond ±1e9 (the physics runs in f32)",
    );
    // Principal moments 0.007, 0.0066, 0.0065 → izz = 0.02 exceeds ixx + iyy.
    assert_refused(
        |u| u.replacen("izz=\"0.00648091\"", "izz=\"0.02\"", 1),
        "link `shoulder_link`",
        shoulder,
        "breaks the triangle inequality",
    );
    assert_refused(
        |u| {
            u.replacen(
                "<geometry><cylinder radius=\"0.06\" length=\"0.1625\"/></geometry></collision>",
                "<geometry><mesh filename=\"meshes/shoulder.stl\"/></geometry></collision>",
                1,
            )
        },
        "link `shoulder_link`",
        shoulder,
        "mesh `meshes/shoulder.stl` does not exist",
    );
    let elbow = line_with("<joint name=\"elbow_joint\"");
    assert_refused(
        |u| {
            u.replacen(
                "<parent link=\"upper_arm_link\"/><child link=\"forearm_link\"/>",
                "<parent link=\"upper_arm_link\"/><child link=\"shoulder_link\"/>",
                1,
            )
        },
        "joint `elbow_joint`",
        elbow,
        "already hangs from joint `shoulder_pan_joint`",
    );
}

#[test]
fn an_axis_of_any_length_well_above_zero_is_normalised() {
    let (_dir, loaded) =
        load_edited(|u| u.replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 2.5\"/>", 1));
    let scene = loaded.expect("a long axis is accepted");
    let chain = scene::chain::read(&scene.robot).expect("chain");
    let pan = chain
        .description
        .joints
        .iter()
        .find(|j| j.name == "shoulder_pan_joint")
        .expect("pan joint");
    assert_eq!(pan.axis.xyz.0, [0.0, 0.0, 1.0]);
}
