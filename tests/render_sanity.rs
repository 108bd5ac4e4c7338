//! Renderer and ground-truth flow: checks against independent computations.

use gazestab::render::camera::{
    left_camera_position_zero_pose, left_camera_zero_pose, optical_pose,
};
use gazestab::render::scene::Surface;
use gazestab::render::{
    ground_truth_flow, PinholeCamera, RenderError, Renderer, Scene, SceneState,
};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

fn yawed(yaw: f64) -> Isometry3<f64> {
    optical_pose(
        left_camera_position_zero_pose(),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

fn render(
    scene: &Scene,
    state: &SceneState,
    cam: &PinholeCamera,
    pose: &Isometry3<f64>,
) -> Vec<u8> {
    let mut img = vec![0u8; cam.pixel_count()];
    Renderer::new()
        .render(scene, state, cam, pose, &mut img)
        .unwrap();
    img
}

/// A ray cast through a pixel hits a surface point that projects back to that pixel.
#[test]
fn ray_through_a_pixel_hits_a_point_projecting_to_it() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let pose = optical_pose(
        left_camera_position_zero_pose(),
        UnitQuaternion::from_euler_angles(0.02, -0.15, 0.3),
    );
    let o = Point3::from(pose.translation.vector);
    for &(u, v) in &[
        (0.0, 0.0),
        (319.5, 239.5),
        (100.25, 400.5),
        (639.0, 479.0),
        (500.0, 20.0),
    ] {
        let dir = pose.rotation * cam.ray_camera(u, v);
        let hit = scene
            .cast_ray(&o, &dir, 1e-3)
            .expect("inside the room every ray hits");
        let (pu, pv, depth) = cam.project(&pose, &hit.point).unwrap();
        assert!(
            (pu - u).abs() < 1e-9 && (pv - v).abs() < 1e-9,
            "({u}, {v}) -> ({pu}, {pv})"
        );
        assert!(
            (depth - hit.t).abs() < 1e-9,
            "t is the depth for unit-z rays"
        );
    }
}

/// A point on the front wall (x = 3 m), seen 0.5 rad to the left and
/// 0.35 rad up, is where the trigonometry says, and it is what that pixel sees.
#[test]
fn front_wall_point_is_where_trigonometry_says() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let pose = left_camera_zero_pose();
    let o = left_camera_position_zero_pose();
    let dx = 3.0 - o.x;
    let (az, el) = (0.5f64, 0.35f64);
    let p = Point3::new(3.0, o.y + dx * az.tan(), o.z + dx * el.tan());
    let (u, v, depth) = cam.project(&pose, &p).unwrap();
    assert!((u - (cam.cx - cam.fx * az.tan())).abs() < 1e-9);
    assert!((v - (cam.cy - cam.fy * el.tan())).abs() < 1e-9);
    assert!((depth - dx).abs() < 1e-12);
    let hit = scene
        .cast_ray(&o, &(pose.rotation * cam.ray_camera(u, v)), 1e-3)
        .unwrap();
    assert_eq!(hit.surface, Surface::Room);
    assert!(
        (hit.point - p).norm() < 1e-9,
        "the pixel sees the wall point"
    );
}

/// Median over the image of the squared central-difference gradient
/// (gray levels²/px²): robust to edges, it measures the texture of surfaces.
fn median_gradient_energy(img: &[f32], w: usize, h: usize) -> f64 {
    let mut e = Vec::with_capacity(w * h);
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let gx = 0.5 * (img[j * w + i + 1] - img[j * w + i - 1]) as f64;
            let gy = 0.5 * (img[(j + 1) * w + i] - img[(j - 1) * w + i]) as f64;
            e.push(gx * gx + gy * gy);
        }
    }
    e.sort_by(f64::total_cmp);
    e[e.len() / 2]
}

#[test]
fn rendered_image_has_contrast_at_several_scales() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    for yaw in [0.0, 0.48, -0.48] {
        let img = render(&scene, &SceneState::default(), &cam, &yawed(yaw));
        let (w, h) = (cam.width, cam.height);
        let full: Vec<f32> = img.iter().map(|&b| b as f32).collect();
        let mean = full.iter().map(|&x| x as f64).sum::<f64>() / full.len() as f64;
        assert!((60.0..200.0).contains(&mean), "mean brightness {mean}");
        // 1/4 resolution by 4×4 box averaging.
        let (w4, h4) = (w / 4, h / 4);
        let mut quarter = vec![0f32; w4 * h4];
        for j in 0..h4 {
            for i in 0..w4 {
                let mut s = 0.0;
                for dj in 0..4 {
                    for di in 0..4 {
                        s += full[(4 * j + dj) * w + 4 * i + di];
                    }
                }
                quarter[j * w4 + i] = s / 16.0;
            }
        }
        let e_full = median_gradient_energy(&full, w, h);
        let e_quarter = median_gradient_energy(&quarter, w4, h4);
        println!("yaw {yaw}: mean {mean:.1}, gradient energy full {e_full:.1}, 1/4 {e_quarter:.1}");
        // Median gradient, full resolution ≥ 3 levels/px; 1/4 resolution ≥ 6
        // levels per (4-px) pixel, i.e. structure at 4–20 px scales too.
        assert!(e_full > 9.0, "full-resolution gradient energy {e_full}");
        assert!(
            e_quarter > 36.0,
            "quarter-resolution gradient energy {e_quarter}"
        );
        // Not saturated: few pure black / white pixels.
        let extreme = img.iter().filter(|&&b| b == 0 || b == 255).count();
        assert!(extreme < img.len() / 100, "{extreme} saturated pixels");
    }
}

#[test]
fn tv_chessboard_is_at_the_image_centre_at_zero_pose() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let pose = left_camera_zero_pose();
    let img = render(&scene, &SceneState::default(), &cam, &pose);
    let (u, v, _) = cam.project(&pose, &scene.fixation_point()).unwrap();
    assert!(
        (u - cam.cx).abs() < 20.0 && (v - cam.cy).abs() < 20.0,
        "fixation point near the centre"
    );
    let px =
        |du: f64, dv: f64| img[(v + dv).round() as usize * cam.width + (u + du).round() as usize];
    // An inner corner of the board is at the fixation point; squares are ≈ 19 px.
    // Upper right (+a, +b) and lower left are white, the other two black.
    let d = 9.0;
    for (du, dv, white) in [(d, -d, true), (-d, d, true), (d, d, false), (-d, -d, false)] {
        let b = px(du, dv);
        assert!(if white { b > 200 } else { b < 50 }, "({du}, {dv}) = {b}");
    }
    // The centre of the image is on the chessboard too.
    let window: Vec<u8> = (220..260)
        .flat_map(|j| (300..340).map(move |i| (i, j)))
        .map(|(i, j)| img[j * 640 + i])
        .collect();
    assert!(window.iter().any(|&b| b > 200) && window.iter().any(|&b| b < 50));
}

#[test]
fn rendering_is_deterministic_across_runs_renderers_and_thread_counts() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let pose = optical_pose(
        left_camera_position_zero_pose(),
        UnitQuaternion::from_euler_angles(0.01, 0.05, -0.2),
    );
    let state = SceneState {
        tv_azimuth_rad: 0.07,
        tv_elevation_rad: 0.0,
        tv_roll_rad: 0.0,
    };
    let mut r = Renderer::new();
    let mut a = vec![0u8; cam.pixel_count()];
    let mut b = vec![1u8; cam.pixel_count()];
    r.render(&scene, &state, &cam, &pose, &mut a).unwrap();
    r.render(&scene, &state, &cam, &pose, &mut b).unwrap();
    assert!(a == b, "same renderer, two frames");
    let c = render(&scene, &state, &cam, &pose);
    assert!(a == c, "fresh renderer");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let d = pool.install(|| render(&scene, &state, &cam, &pose));
    assert!(a == d, "one thread");
    let pool3 = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let e = pool3.install(|| render(&scene, &state, &cam, &pose));
    assert!(a == e, "three threads");
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let mut r = Renderer::new();
    let mut small = vec![7u8; 100];
    assert_eq!(
        r.render(
            &scene,
            &SceneState::default(),
            &cam,
            &left_camera_zero_pose(),
            &mut small
        ),
        Err(RenderError::BufferSize {
            expected: 640 * 480,
            got: 100
        })
    );
    assert!(small.iter().all(|&b| b == 7), "nothing written");
    let mut img = vec![7u8; cam.pixel_count()];
    let mut nan_pose = left_camera_zero_pose();
    nan_pose.translation.vector.x = f64::NAN;
    assert_eq!(
        r.render(&scene, &SceneState::default(), &cam, &nan_pose, &mut img),
        Err(RenderError::InvalidPose)
    );
    assert!(img.iter().all(|&b| b == 0), "black frame");
    let nan_state = SceneState {
        tv_azimuth_rad: f64::NAN,
        ..Default::default()
    };
    assert_eq!(
        r.render(&scene, &nan_state, &cam, &left_camera_zero_pose(), &mut img),
        Err(RenderError::InvalidState)
    );
    let mut bad_cam = cam;
    bad_cam.fx = 0.0;
    assert!(matches!(
        r.render(
            &scene,
            &SceneState::default(),
            &bad_cam,
            &left_camera_zero_pose(),
            &mut img
        ),
        Err(RenderError::InvalidCamera(_))
    ));
    // Odd poses: outside the room, inside a box, looking straight up or down,
    // huge values; any size. They must not panic.
    let odd = [
        optical_pose(Point3::new(10.0, 3.0, 5.0), UnitQuaternion::identity()),
        optical_pose(Point3::new(2.23, 0.0, 1.6), UnitQuaternion::identity()),
        optical_pose(
            Point3::new(0.2, 0.0, 1.6),
            UnitQuaternion::from_euler_angles(0.0, -std::f64::consts::FRAC_PI_2, 0.0),
        ),
        optical_pose(
            Point3::new(0.2, 0.0, 1.6),
            UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
        ),
        optical_pose(
            Point3::new(1e30, -1e30, 1e30),
            UnitQuaternion::from_euler_angles(1.0, 2.0, 3.0),
        ),
    ];
    for (k, pose) in odd.iter().enumerate() {
        let c = PinholeCamera::from_hfov(37 + k, 5 + 3 * k, 10.0 + 30.0 * k as f64).unwrap();
        let mut img = vec![0u8; c.pixel_count()];
        r.render(&scene, &SceneState::default(), &c, pose, &mut img)
            .unwrap();
        let mut flow = vec![0f32; 2 * c.pixel_count()];
        let mut valid = vec![0u8; c.pixel_count()];
        ground_truth_flow(
            &scene,
            &SceneState::default(),
            pose,
            &SceneState::default(),
            &odd[0],
            &c,
            &mut flow,
            &mut valid,
        )
        .unwrap();
        assert!(flow.iter().all(|f| f.is_finite()));
    }
}

/// Pure camera yaw by θ: the ground truth at the principal point is
/// (f · tan θ, 0), and everywhere it is the rotation homography.
#[test]
fn ground_truth_of_a_pure_yaw_is_the_rotation_homography() {
    let scene = Scene::kitchen();
    let mut cam = PinholeCamera::wide_default();
    (cam.cx, cam.cy) = (320.0, 240.0); // principal point on a pixel centre
    let theta = 0.01;
    let (p0, p1) = (yawed(0.0), yawed(theta));
    let n = cam.pixel_count();
    let (mut flow, mut valid) = (vec![0f32; 2 * n], vec![0u8; n]);
    let s = SceneState::default();
    let stats = ground_truth_flow(&scene, &s, &p0, &s, &p1, &cam, &mut flow, &mut valid).unwrap();
    let c = 240 * cam.width + 320;
    assert_eq!(valid[c], 1);
    assert!(
        (flow[2 * c] as f64 - cam.fx * theta.tan()).abs() < 1e-4,
        "u flow {}",
        flow[2 * c]
    );
    assert!(flow[2 * c + 1].abs() < 1e-4);
    // Homography: the ray of (u, v) in camera 0, expressed in camera 1.
    let rel = p1.rotation.inverse() * p0.rotation;
    for &(i, j) in &[(0usize, 0usize), (100, 400), (600, 50), (320, 470)] {
        let r1: Vector3<f64> = rel * cam.ray_camera(i as f64, j as f64);
        let (u1, v1) = (cam.fx * r1.x / r1.z + cam.cx, cam.fy * r1.y / r1.z + cam.cy);
        let k = j * cam.width + i;
        assert!(
            (flow[2 * k] as f64 - (u1 - i as f64)).abs() < 1e-3,
            "({i},{j})"
        );
        assert!(
            (flow[2 * k + 1] as f64 - (v1 - j as f64)).abs() < 1e-3,
            "({i},{j})"
        );
    }
    // Yaw to the left: the scene moves right; the right border leaves the view.
    assert!((0..cam.height).all(|j| valid[j * cam.width + cam.width - 1] == 0));
    assert!(stats.valid > n * 9 / 10, "{} valid", stats.valid);
}

/// The TV picture moved by δ (azimuth): screen points move by −f · tan δ
/// (the screen plane is at the distance of the angles' reference viewpoint),
/// everything else stays.
#[test]
fn ground_truth_of_a_target_motion_moves_only_the_screen() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let pose = left_camera_zero_pose();
    let s0 = SceneState::default();
    let delta = 0.01;
    let s1 = SceneState {
        tv_azimuth_rad: delta,
        ..Default::default()
    };
    let n = cam.pixel_count();
    let (mut flow, mut valid) = (vec![0f32; 2 * n], vec![0u8; n]);
    ground_truth_flow(&scene, &s0, &pose, &s1, &pose, &cam, &mut flow, &mut valid).unwrap();
    let o = Point3::from(pose.translation.vector);
    let (mut on, mut off) = (0, 0);
    for j in (0..cam.height).step_by(3) {
        for i in (0..cam.width).step_by(3) {
            let k = j * cam.width + i;
            let hit = scene
                .cast_ray(
                    &o,
                    &(pose.rotation * cam.ray_camera(i as f64, j as f64)),
                    1e-3,
                )
                .unwrap();
            let (fu, fv) = (flow[2 * k] as f64, flow[2 * k + 1] as f64);
            if scene.is_screen(&hit) {
                if valid[k] == 1 {
                    let expect = -cam.fx * delta.tan() * scene.tv.viewing_distance() / hit.t;
                    assert!(
                        (fu - expect).abs() < 1e-3 && fv.abs() < 1e-3,
                        "({i},{j}) {fu} {fv}"
                    );
                    on += 1;
                }
            } else {
                assert!(
                    fu.abs() < 1e-6 && fv.abs() < 1e-6 && valid[k] == 1,
                    "static point ({i},{j}) moved: {fu} {fv}"
                );
                off += 1;
            }
        }
    }
    assert!(on > 1000 && off > 1000, "{on} on screen, {off} off");
}

/// Occlusion: a point hidden at instant 1 behind a nearer object is invalid.
#[test]
fn ground_truth_marks_occluded_points_invalid() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    // Translate the camera sideways by 0.3 m: parts of the wall behind the
    // TV pole and the TV get occluded/disoccluded.
    let p0 = left_camera_zero_pose();
    let mut p1 = p0;
    p1.translation.vector.y -= 0.3;
    let n = cam.pixel_count();
    let (mut flow, mut valid) = (vec![0f32; 2 * n], vec![0u8; n]);
    let s = SceneState::default();
    ground_truth_flow(&scene, &s, &p0, &s, &p1, &cam, &mut flow, &mut valid).unwrap();
    let o1 = Point3::from(p1.translation.vector);
    let mut occluded = 0;
    for k in 0..n {
        let (i, j) = ((k % cam.width) as f64, (k / cam.width) as f64);
        let (u1, v1) = (i + flow[2 * k] as f64, j + flow[2 * k + 1] as f64);
        if valid[k] == 0 && cam.contains(u1, v1) {
            occluded += 1;
        }
        if valid[k] == 1 && k % 97 == 0 {
            // Valid: the pixel at instant 1 sees the same point (same depth).
            let o0 = Point3::from(p0.translation.vector);
            let h0 = scene
                .cast_ray(&o0, &(p0.rotation * cam.ray_camera(i, j)), 1e-3)
                .unwrap();
            let h1 = scene
                .cast_ray(&o1, &(p1.rotation * cam.ray_camera(u1, v1)), 1e-3)
                .unwrap();
            assert!((h0.point - h1.point).norm() < 1e-3, "pixel {k}");
        }
    }
    assert!(occluded > 500, "{occluded} occluded pixels");
}

#[test]
fn ground_truth_rejects_bad_buffers() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let p = left_camera_zero_pose();
    let s = SceneState::default();
    let (mut flow, mut valid) = (vec![0f32; 10], vec![0u8; cam.pixel_count()]);
    assert!(matches!(
        ground_truth_flow(&scene, &s, &p, &s, &p, &cam, &mut flow, &mut valid),
        Err(RenderError::BufferSize { .. })
    ));
}

/// Brightness constancy along the ground-truth flow: for a sub-pixel camera
/// motion, frame 1 sampled at `x + flow(x)` reproduces frame 0 to about the
/// 8-bit quantisation, on smooth-flow pixels. This checks the renderer's
/// anti-aliasing (no shimmer: appearance moves with the surface) and the
/// ground truth together, without an optical-flow estimator.
#[test]
fn frames_are_consistent_with_the_ground_truth_flow() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let (w, h) = (cam.width, cam.height);
    let s = SceneState::default();
    for (yaw0, dyaw, dpitch) in [
        (0.1, 0.0007, 0.0),
        (0.1, 0.003, 0.0),
        (-0.3, 0.0, 0.004),
        (0.0, 0.004, -0.002),
    ] {
        let p0 = yawed(yaw0);
        let p1 = optical_pose(
            left_camera_position_zero_pose(),
            UnitQuaternion::from_euler_angles(0.0, dpitch, yaw0 + dyaw),
        );
        let i0 = render(&scene, &s, &cam, &p0);
        let i1 = render(&scene, &s, &cam, &p1);
        let (mut flow, mut valid) = (vec![0f32; 2 * w * h], vec![0u8; w * h]);
        ground_truth_flow(&scene, &s, &p0, &s, &p1, &cam, &mut flow, &mut valid).unwrap();
        let at = |img: &[u8], x: f64, y: f64| {
            let (xf, yf) = (x.floor(), y.floor());
            let (ax, ay) = (x - xf, y - yf);
            let (xi, yi) = (xf as usize, yf as usize);
            let p = |i: usize, j: usize| img[j * w + i] as f64;
            let top = p(xi, yi) * (1.0 - ax) + p(xi + 1, yi) * ax;
            let bot = p(xi, yi + 1) * (1.0 - ax) + p(xi + 1, yi + 1) * ax;
            top * (1.0 - ay) + bot * ay
        };
        let (mut warped, mut static_diff, mut n) = (0.0, 0.0, 0usize);
        for j in 2..h - 2 {
            for i in 2..w - 2 {
                let k = j * w + i;
                // Smooth flow in the 5×5 neighbourhood: no depth edge nearby.
                let smooth = (-2i64..=2).all(|dj| {
                    (-2i64..=2).all(|di| {
                        let q = (k as i64 + dj * w as i64 + di) as usize;
                        valid[q] == 1
                            && (flow[2 * q] - flow[2 * k]).abs() < 0.02
                            && (flow[2 * q + 1] - flow[2 * k + 1]).abs() < 0.02
                    })
                });
                if !smooth {
                    continue;
                }
                let (x1, y1) = (
                    i as f64 + flow[2 * k] as f64,
                    j as f64 + flow[2 * k + 1] as f64,
                );
                if x1 < 0.0 || y1 < 0.0 || x1 >= (w - 1) as f64 || y1 >= (h - 1) as f64 {
                    continue;
                }
                warped += (at(&i1, x1, y1) - i0[k] as f64).abs();
                static_diff += (i1[k] as f64 - i0[k] as f64).abs();
                n += 1;
            }
        }
        let (warped, static_diff) = (warped / n as f64, static_diff / n as f64);
        println!("yaw {yaw0} +{dyaw}, pitch +{dpitch}: {n} px, |I1(x+f) − I0| {warped:.3}, |I1 − I0| {static_diff:.3}");
        assert!(n > w * h / 2);
        assert!(warped < 1.5, "mean residual {warped} gray levels");
        // The motion is visible and compensated (bilinear interpolation of the
        // 8-bit frame costs ≈ 0.5–0.9 levels by itself, hence the looser bound
        // for the 0.3 px motion).
        let ratio = if dyaw + dpitch.abs() < 0.001 {
            0.6
        } else {
            0.3
        };
        assert!(
            warped < ratio * static_diff,
            "residual {warped} vs uncompensated {static_diff}"
        );
    }
}
