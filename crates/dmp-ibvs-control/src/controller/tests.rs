use super::*;
use crate::demonstration::Demonstration;
use crate::dmp::Gains;
use nalgebra::{Translation3, Vector3};

/// A controller for a DMP taught on a straight minimum-jerk demonstration, goal features of a
/// square seen from 0.4 m.
fn controller(params: Params) -> SwitchedController {
    let gains = Gains::PAPER;
    let start = Isometry3::translation(0.2, 0.1, 0.3);
    let demonstration =
        Demonstration::minimum_jerk(&start, &Vector3::new(0.1, 0.05, 0.1), 25.0, 50.0)
            .expect("demonstration");
    let weights = dmp::fit(&demonstration, gains, 10, 10).expect("fit");
    SwitchedController::new(params, weights, goal()).expect("valid parameters")
}

fn goal() -> Goal {
    let h = 0.05 / 0.4;
    Goal {
        s_star: FeatureVector::from_column_slice(&[-h, -h, h, -h, h, h, -h, h]),
        z_star: [0.4; POINTS],
        goal_from_target: Isometry3::translation(0.0, 0.0, 0.4),
    }
}

fn input(t: f64, camera: Camera) -> Input {
    Input {
        t,
        dt: 0.01,
        pose: CameraPose::in_goal_frame(Isometry3::from_parts(
            Translation3::new(0.01, 0.0, 0.0),
            UnitQuaternion::identity(),
        )),
        twist: Vector6::new(0.3, 0.0, 0.0, 0.0, 0.4, 0.0),
        camera,
    }
}

/// The reasons of the switches follow what the camera saw: usable features bring IBVS in, an
/// error outside the band or a lost frame hand the DMP back, each named; between frames the
/// held features decide.
#[test]
fn each_switch_carries_its_reason() {
    let mut c = controller(Params::paper(400.0));
    let near = goal().s_star.add_scalar(0.01);
    let far = goal().s_star.add_scalar(1.0);
    let out = c.step(&input(0.0, Camera::NotFound));
    assert_eq!((out.mode, out.switch), (Mode::Dmp, None));
    let out = c.step(&input(0.01, Camera::Found(near)));
    assert_eq!(out.switch, Some(SwitchReason::FeaturesUsable));
    assert!(out.usable && out.v_v.is_some() && out.v_d.is_none());
    let out = c.step(&input(0.02, Camera::NoNewFrame));
    assert_eq!(
        (out.mode, out.switch),
        (Mode::Ibvs, None),
        "the features hold"
    );
    let out = c.step(&input(0.03, Camera::Found(far)));
    assert_eq!(out.switch, Some(SwitchReason::LeftBand));
    assert!(!out.usable && out.e_i.is_some());
    let out = c.step(&input(0.04, Camera::Found(near)));
    assert_eq!(out.switch, Some(SwitchReason::FeaturesUsable));
    let out = c.step(&input(0.05, Camera::NotFound));
    assert_eq!(out.switch, Some(SwitchReason::FeaturesLost));
    assert!(out.e_i.is_none() && out.v_d.is_some());
}

/// The twist out is the twist in plus the acceleration held over dt; at a switch to the DMP
/// resumed as printed with `handover.max_twist`, from the bounded twist.
#[test]
fn the_twist_out_integrates_the_acceleration_from_the_handed_over_twist() {
    let mut params = Params::paper(400.0);
    params.resume = DmpResume::AsPrinted;
    params.handover.max_twist = Some([0.1, 0.2]);
    let mut c = controller(params);
    let near = goal().s_star.add_scalar(0.01);
    // Algorithm 1 takes IBVS at t > t_v + t_c only: not at t = 0.
    c.step(&input(0.0, Camera::NotFound));
    let out = c.step(&input(0.01, Camera::Found(near)));
    assert_eq!(out.mode, Mode::Ibvs);
    let expected = input(0.0, Camera::NoNewFrame).twist + out.accel * 0.01;
    assert!((out.twist - expected).norm() < 1e-15);
    let out = c.step(&input(0.02, Camera::NotFound));
    assert_eq!(out.switch, Some(SwitchReason::FeaturesLost));
    // ‖v‖ = 0.3 bounded to 0.1, ‖ω‖ = 0.4 to 0.2.
    let handed = Vector6::new(0.1, 0.0, 0.0, 0.0, 0.2, 0.0);
    assert!((out.twist - (handed + out.accel * 0.01)).norm() < 1e-15);
}

/// Resumed from the current state (the default), a hand-back starts the DMP at rest with its
/// phase at 1 and its forcing term scaled by e_p over the demonstration's start: the
/// acceleration is (eq:Combined_DMP_dynamics) with ξ = 0, computed here from the gains and the
/// forcing term at z = 1, and the twist out is that acceleration over dt.
#[test]
fn a_hand_back_resumes_the_dmp_from_the_current_state() {
    let mut c = controller(Params::paper(400.0));
    let near = goal().s_star.add_scalar(0.01);
    c.step(&input(0.0, Camera::NotFound));
    let out = c.step(&input(0.01, Camera::Found(near)));
    assert_eq!(out.mode, Mode::Ibvs);
    let out = c.step(&input(0.02, Camera::NotFound));
    assert_eq!(out.switch, Some(SwitchReason::FeaturesLost));
    let w = c.weights();
    let e_p = Vector6::new(0.01, 0.0, 0.0, 0.0, 0.0, 0.0);
    let scale = Vector6::from_fn(|k, _| match w.start[k] {
        s if s.abs() < 1e-6 => 0.0,
        s if k < 3 => (e_p[k] / s).clamp(-1.0, 1.0),
        s => e_p[k] / s,
    });
    assert_eq!(out.forcing_scale, scale);
    let g = &w.gains;
    let stiffness = Vector6::new(
        g.alpha_v * g.beta_v,
        g.alpha_v * g.beta_v,
        g.alpha_v * g.beta_v,
        g.alpha_w * g.beta_w,
        g.alpha_w * g.beta_w,
        g.alpha_w * g.beta_w,
    );
    let forcing = w.forcing(1.0, 1.0).component_mul(&scale);
    let expected = (-stiffness.component_mul(&e_p) + forcing) / (g.tau * g.tau);
    assert!(
        (out.accel - expected).norm() < 1e-12,
        "{} against {expected}",
        out.accel
    );
    assert!((out.twist - out.accel * 0.01).norm() < 1e-15, "from rest");
    assert!(
        out.phase.z_p > 0.999 && out.phase.z_o > 0.999,
        "{:?}",
        out.phase
    );
}

/// IBVS alone without usable features stops the camera instead of moving it blind.
#[test]
fn ibvs_alone_halts_without_features() {
    let mut params = Params::paper(400.0);
    params.controller = Controller::Ibvs;
    let mut c = controller(params);
    let out = c.step(&input(0.0, Camera::NotFound));
    assert!(out.halted && out.mode == Mode::Ibvs);
    assert_eq!((out.twist, out.accel), (Vector6::zeros(), Vector6::zeros()));
    assert!(out.v_v.is_none());
    let out = c.step(&input(0.01, Camera::Found(goal().s_star)));
    assert!(!out.halted && out.twist != Vector6::zeros());
}

/// Parameters out of range are refused at construction, named by the key a scene file gives
/// them, before a step can run on them.
#[test]
fn bad_parameters_are_refused_with_their_key() {
    let refused = |change: &dyn Fn(&mut Params)| {
        let mut params = Params::paper(400.0);
        change(&mut params);
        let weights = controller(Params::paper(400.0)).weights().clone();
        SwitchedController::new(params, weights, goal())
            .err()
            .map(|e| e.key)
    };
    assert_eq!(refused(&|_| {}), None);
    assert_eq!(
        refused(&|p| p.supervisor.n_0 = p.supervisor.n_bar),
        Some("supervisor.n_0".to_owned())
    );
    assert_eq!(
        refused(&|p| p.ibvs.k_v = f64::NAN),
        Some("ibvs.k_v".to_owned())
    );
    assert_eq!(
        refused(&|p| p.handover.usable_dwell = -1.0),
        Some("handover.usable_dwell".to_owned())
    );
    assert_eq!(refused(&|p| p.focal_px = 0.0), Some("camera.fx".to_owned()));
}

/// A retune its parameter's check refuses changes nothing.
#[test]
fn a_refused_retune_changes_nothing() {
    let mut c = controller(Params::paper(400.0));
    let error = c.retune(Tuning::KP(-1.0)).expect_err("refused");
    assert_eq!(error.key, "ibvs.k_p");
    assert_eq!(c.ibvs().k_p, IbvsSpec::default().k_p);
    c.retune(Tuning::KP(2.0)).expect("accepted");
    assert_eq!((c.ibvs().k_p, c.params().ibvs.k_p), (2.0, 2.0));
}

/// PBVS (`servo.law = "pbvs"`) runs on the target's pose: a frame without one is not usable
/// (the DMP stays, and a lost pose hands the DMP back as `PoseLost`); with one, the acceleration
/// is the closed form `ξ̇_c = −k_p (R_c^{c*ᵀ} t, θu) − k_v ξ_c` of the estimated `T_c^{c*}`,
/// converted to c* (here R = I: `[v̇ + ω × v; ω̇]`).
#[test]
fn a_pose_law_runs_on_the_estimated_pose_and_names_its_absence() {
    let mut params = Params::paper(400.0);
    params.servo.law = ServoLaw::Pbvs;
    let mut c = controller(params);
    let near = goal().s_star.add_scalar(0.01);
    let out = c.step(&input(0.0, Camera::Found(near)));
    assert_eq!((out.mode, out.usable), (Mode::Dmp, false), "no pose");
    let camera_from_target = Isometry3::from_parts(
        Translation3::new(0.02, -0.01, 0.45),
        UnitQuaternion::from_euler_angles(0.1, -0.05, 0.2),
    );
    let pose = TargetPose {
        camera_from_target,
        depths: [0.45; POINTS],
    };
    let out = c.step(&input(0.01, Camera::FoundWithPose(near, pose)));
    assert_eq!(out.switch, Some(SwitchReason::FeaturesUsable));
    let goal_from_camera = goal().goal_from_target * camera_from_target.inverse();
    let rotation = goal_from_camera.rotation;
    let twist = input(0.0, Camera::NoNewFrame).twist;
    let (v, w) = (twist.fixed_rows::<3>(0), twist.fixed_rows::<3>(3));
    let v_dot = -5.0 * (rotation.inverse() * goal_from_camera.translation.vector) - 10.0 * v;
    let w_dot = -5.0 * rotation.scaled_axis() - 10.0 * w;
    let expected =
        Vector6::from_iterator((v_dot + w.cross(&v)).iter().chain(w_dot.iter()).copied());
    assert!(
        (out.accel - expected).amax() < 1e-12,
        "{} vs {expected}",
        out.accel
    );
    assert!(out.v_v.is_none(), "V_v is the paper's IBVS's");
    let out = c.step(&input(0.02, Camera::Found(near)));
    assert_eq!(out.switch, Some(SwitchReason::PoseLost));
}
