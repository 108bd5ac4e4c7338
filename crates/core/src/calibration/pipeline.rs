//! The offline calibration of a recording: the estimators of this module chained on the
//! samples a run recorded, with the stretches the controller flagged as faulty left out.
//!
//! 1. The forward model (eqs. 5–8, [`crate::control::ForwardModel`]) predicts the gyro and
//!    slip reafference at every encoder sample, from the encoder positions and their central
//!    differences (a velocity at the sample's own time, not half a period earlier).
//! 2. Gyro time offset: [`time_offset::scan`] of the affine fit `a(t) ≈ M·r(t − δ) + b`.
//! 3. Bias and scale at that offset: [`bias_scale::fit_affine`]; mounting rotation:
//!    [`rotation::wahba`] on `S⁻¹(a − b)` against `r`.
//! 4. Camera time offset: [`time_offset::scan`] of [`camera::fit_similarity`] of each slip
//!    against the prediction averaged over its frame interval shifted by `−δ`; focal-length
//!    factor and roll at that offset.
//! 5. A parameter is *determined* when its standard deviation is at most half its
//!    tolerance ([`Tolerances`]) and the fit explains at least [`MIN_EXPLAINED`] of the
//!    sensor's variance; otherwise it is reported as not excited by the motion and left at
//!    its nominal value.

use super::{bias_scale, camera, rotation, time_offset, Estimate, HeadCalibration};
use crate::control::{ForwardModel, GyroSample, ImageRate, SlipSample};
use crate::robot::Robot;
use nalgebra::Vector3;

/// Smallest fraction of a sensor's variance its fit must explain for any of its parameters
/// to count as determined (below it the data are mostly noise or unmodelled motion).
pub const MIN_EXPLAINED: f64 = 0.5;

/// What a run recorded, raw (before any correction), as the controller received it.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// Encoder sample times (s).
    pub encoder_t: Vec<f64>,
    /// Encoder positions per sample (`q` order).
    pub encoder_q: Vec<Vec<f64>>,
    /// Gyro samples with their stamps.
    pub gyro: Vec<GyroSample>,
    /// Slip samples with their frame times.
    pub slip: Vec<SlipSample>,
    /// Stretches `[t0, t1]` (s) in which the controller flagged a fault of the encoders (or
    /// of no particular sensor): every sensor's samples are left out there.
    pub faulty: Vec<(f64, f64)>,
    /// Stretches flagged with a gyro fault: the gyro's samples are left out there.
    pub faulty_gyro: Vec<(f64, f64)>,
    /// Stretches flagged with a slip fault: the slip's samples are left out there.
    pub faulty_slip: Vec<(f64, f64)>,
    /// Depth (m) of the fixation point from the camera, for the slip's translation term.
    pub depth_m: f64,
}

/// How precise an estimate must be to be used (its standard deviation at most half of it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// IMU rotation, per axis (degrees).
    pub rotation_deg: f64,
    /// Gyro bias (rad/s).
    pub bias_rad_s: f64,
    /// Gyro scale.
    pub scale: f64,
    /// Time offsets (s).
    pub time_s: f64,
    /// Focal-length factor.
    pub focal: f64,
    /// Camera roll (degrees).
    pub roll_deg: f64,
}

impl Default for Tolerances {
    /// Issue #20's targets: 0.5°, 2 ms, 1 %; bias 1e-3 rad/s (0.06 °/s), scale 1 %, roll 0.5°.
    fn default() -> Self {
        Tolerances {
            rotation_deg: 0.5,
            bias_rad_s: 1e-3,
            scale: 0.01,
            time_s: 0.002,
            focal: 0.01,
            roll_deg: 0.5,
        }
    }
}

/// Options of [`calibrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Offsets scanned: `±scan_s` (s).
    pub scan_s: f64,
    /// Scan step (s).
    pub step_s: f64,
    /// Margin (s) added before and after each faulty stretch.
    pub fault_margin_s: f64,
    /// Precision required of each parameter.
    pub tolerances: Tolerances,
    /// Fit the time offsets blind to the directions in which the head configuration's
    /// unmeasured rotational joint (`unknown_perturbation`, e.g. the platform) moves the gyro
    /// and the image, which the reafference cannot explain.
    pub project_unknown: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            scan_s: 0.1,
            step_s: 0.001,
            fault_margin_s: 0.3,
            tolerances: Tolerances::default(),
            project_unknown: true,
        }
    }
}

/// One estimated parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Name, as in the `[calibration]` table (`gyro_scale[0]`, …).
    pub name: String,
    /// Unit of value and std.
    pub unit: &'static str,
    /// The estimate (value and 1σ) in that unit.
    pub estimate: Estimate,
    /// Determined well enough to be written to the head configuration.
    pub determined: bool,
    /// Why not, when not.
    pub note: String,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Every parameter, determined or not.
    pub parameters: Vec<Parameter>,
    /// The head's sensor errors: the determined parameters, the rest nominal.
    pub calibration: HeadCalibration,
    /// RMS gyro residual `a − r` (rad/s) with no correction and zero offset.
    pub gyro_residual_before: f64,
    /// RMS gyro residual after the correction.
    pub gyro_residual_after: f64,
    /// RMS slip residual (rad/s) before.
    pub slip_residual_before: f64,
    /// RMS slip residual after.
    pub slip_residual_after: f64,
    /// Fraction of the gyro afference's variance the fit explains.
    pub gyro_explained: f64,
    /// Fraction of the slip's variance the fit explains.
    pub slip_explained: f64,
    /// Condition number of the gyro fit's normal matrix (∞: some axis not excited).
    pub gyro_condition: f64,
    /// Condition number of the rotation's information.
    pub rotation_condition: f64,
    /// The faulty stretches left out for every sensor (with the margin), s.
    pub excluded: Vec<(f64, f64)>,
    /// …for the gyro (its own faults and those of every sensor).
    pub excluded_gyro: Vec<(f64, f64)>,
    /// …for the slip.
    pub excluded_slip: Vec<(f64, f64)>,
    /// Gyro samples, slip samples left out (faulty stretches or non-finite).
    pub excluded_samples: (usize, usize),
    /// Gyro and slip samples used.
    pub used_samples: (usize, usize),
    /// What the reader should know (one line each).
    pub notes: Vec<String>,
}

/// Why a recording cannot be calibrated.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationError(pub String);

impl std::fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CalibrationError {}

/// Merges overlapping stretches after widening each by `margin`.
fn widen(stretches: &[(f64, f64)], margin: f64) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = stretches
        .iter()
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|&(a, b)| (a.min(b) - margin, a.max(b) + margin))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::new();
    for s in v {
        match out.last_mut() {
            Some(last) if s.0 <= last.1 => last.1 = last.1.max(s.1),
            _ => out.push(s),
        }
    }
    out
}

fn inside(stretches: &[(f64, f64)], t0: f64, t1: f64) -> bool {
    stretches.iter().any(|&(a, b)| t1 >= a && t0 <= b)
}

/// The reafference at the encoder samples: times, gyro and slip.
struct Predicted {
    t: Vec<f64>,
    gyro: Vec<Vector3<f64>>,
    slip: Vec<Vector3<f64>>,
    /// Axis of the first unmeasured rotational joint in the IMU link frame (zeros: none).
    unknown_imu: Vec<Vector3<f64>>,
    /// Image direction `(−c_y, c_x, 0)` of a rotation about it (camera frame, unit or zero).
    unknown_image: Vec<Vector3<f64>>,
    max_gap: f64,
}

impl Predicted {
    fn gyro_at(&self, t: f64) -> Option<Vector3<f64>> {
        time_offset::interpolate(&self.t, &self.gyro, t, self.max_gap)
    }

    fn unknown_imu_at(&self, t: f64) -> Vector3<f64> {
        time_offset::interpolate(&self.t, &self.unknown_imu, t, self.max_gap).unwrap_or_default()
    }

    fn unknown_image_at(&self, t: f64) -> Vector3<f64> {
        time_offset::interpolate(&self.t, &self.unknown_image, t, self.max_gap).unwrap_or_default()
    }

    /// The slip predicted over a frame interval: the mean of 5 points in it.
    fn slip_over(&self, t0: f64, t1: f64) -> Option<ImageRate> {
        let mut acc = Vector3::zeros();
        for i in 0..5 {
            let t = t0 + (t1 - t0) * (i as f64 + 0.5) / 5.0;
            acc += time_offset::interpolate(&self.t, &self.slip, t, self.max_gap)?;
        }
        Some(ImageRate::new(acc.x / 5.0, acc.y / 5.0))
    }
}

fn predict(
    robot: &Robot,
    rec: &Recording,
    excluded: &[(f64, f64)],
) -> Result<Predicted, CalibrationError> {
    let nq = robot.nq();
    if rec.encoder_t.len() != rec.encoder_q.len() {
        return Err(CalibrationError(
            "encoder times and positions differ in number".into(),
        ));
    }
    if let Some(q) = rec.encoder_q.iter().find(|q| q.len() != nq) {
        return Err(CalibrationError(format!(
            "the recording has {} joints, robot '{}' {nq}: calibrate with the robot it was recorded with",
            q.len(),
            robot.name
        )));
    }
    let mut dts: Vec<f64> = rec
        .encoder_t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    dts.sort_by(f64::total_cmp);
    let Some(&period) = dts.get(dts.len() / 2) else {
        return Err(CalibrationError("fewer than two encoder samples".into()));
    };
    let max_gap = 2.5 * period;
    let mut fm = ForwardModel::new(robot);
    let mut out = Predicted {
        t: Vec::new(),
        gyro: Vec::new(),
        slip: Vec::new(),
        unknown_imu: Vec::new(),
        unknown_image: Vec::new(),
        max_gap,
    };
    let unknown = (0..nq).find(|&qi| {
        robot.joints[qi].role == crate::robot::Role::UnknownPerturbation
            && robot.model.joints[robot.model.q_joints[qi]]
                .kind
                .is_rotational()
    });
    let mut qd = vec![0.0; nq];
    let z = if rec.depth_m.is_finite() && rec.depth_m > 0.05 {
        rec.depth_m
    } else {
        2.0
    };
    for k in 1..rec.encoder_t.len().saturating_sub(1) {
        let (t0, t, t1) = (rec.encoder_t[k - 1], rec.encoder_t[k], rec.encoder_t[k + 1]);
        if !(t1 > t0 && t1 - t0 <= max_gap) || inside(excluded, t0, t1) {
            continue;
        }
        let (a, b, q) = (
            &rec.encoder_q[k - 1],
            &rec.encoder_q[k + 1],
            &rec.encoder_q[k],
        );
        for i in 0..nq {
            qd[i] = (b[i] - a[i]) / (t1 - t0);
        }
        if !(q.iter().chain(&qd).all(|v| v.is_finite())) {
            continue;
        }
        if let Some(r) = fm.predict(robot, q, &qd, z) {
            let (mut ui, mut uc) = (Vector3::zeros(), Vector3::zeros());
            if let Some(qi) = unknown {
                let d = fm.data();
                let axis = d.joint_axis[robot.model.q_joints[qi]];
                ui = d.link_pose[robot.imu_link]
                    .rotation
                    .inverse_transform_vector(&axis);
                let c = d.link_pose[robot.camera_link]
                    .rotation
                    .inverse_transform_vector(&axis);
                uc = Vector3::new(-c.y, c.x, 0.0);
                uc = if uc.norm() > 0.1 {
                    uc.normalize()
                } else {
                    Vector3::zeros()
                };
            }
            out.t.push(t);
            out.gyro.push(r.gyro);
            out.slip.push(Vector3::new(r.slip.u, r.slip.v, 0.0));
            out.unknown_imu.push(ui);
            out.unknown_image.push(uc);
        }
    }
    if out.t.len() < 10 {
        return Err(CalibrationError(
            "fewer than 10 usable encoder samples outside the faulty stretches".into(),
        ));
    }
    Ok(out)
}

fn variance_total(a: &[Vector3<f64>]) -> f64 {
    let n = a.len().max(1) as f64;
    let mean = a.iter().fold(Vector3::zeros(), |s, x| s + x) / n;
    a.iter().map(|x| (x - mean).norm_squared()).sum()
}

/// Calibrates `robot`'s sensors from `rec` (see the module documentation).
pub fn calibrate(
    robot: &Robot,
    rec: &Recording,
    opt: &Options,
) -> Result<Calibration, CalibrationError> {
    let tol = opt.tolerances;
    let excluded = widen(&rec.faulty, opt.fault_margin_s);
    let union = |extra: &[(f64, f64)]| {
        let mut v = rec.faulty.clone();
        v.extend_from_slice(extra);
        widen(&v, opt.fault_margin_s)
    };
    let excluded_gyro = union(&rec.faulty_gyro);
    let excluded_slip = union(&rec.faulty_slip);
    let pred = predict(robot, rec, &excluded)?;
    let mut notes = Vec::new();
    // Gyro samples outside the faulty stretches.
    let gyro: Vec<GyroSample> = rec
        .gyro
        .iter()
        .copied()
        .filter(|g| {
            g.t.is_finite()
                && g.omega.iter().all(|v| v.is_finite())
                && !inside(&excluded_gyro, g.t, g.t)
        })
        .collect();
    let slip: Vec<SlipSample> = rec
        .slip
        .iter()
        .copied()
        .filter(|s| {
            s.t_prev.is_finite()
                && s.t_next > s.t_prev
                && s.rate.is_finite()
                && s.confidence > 0.0
                && !inside(&excluded_slip, s.t_prev, s.t_next)
        })
        .collect();
    // Only samples the prediction covers at every offset scanned: the fits of the scan then
    // see the same samples, and their residuals compare.
    let covered = |t0: f64, t1: f64| {
        (0..=20).all(|i| {
            let d = -opt.scan_s + 2.0 * opt.scan_s * i as f64 / 20.0;
            pred.gyro_at(t0 - d).is_some() && pred.gyro_at(t1 - d).is_some()
        })
    };
    let gyro: Vec<GyroSample> = gyro.into_iter().filter(|g| covered(g.t, g.t)).collect();
    let slip: Vec<SlipSample> = slip
        .into_iter()
        .filter(|s| covered(s.t_prev, s.t_next))
        .collect();
    let excluded_samples = (rec.gyro.len() - gyro.len(), rec.slip.len() - slip.len());
    let list = |v: &[(f64, f64)]| {
        v.iter()
            .map(|(a, b)| format!("[{a:.2}, {b:.2}] s"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (what, v, n) in [
        ("gyro", &excluded_gyro, excluded_samples.0),
        ("slip", &excluded_slip, excluded_samples.1),
    ] {
        if !v.is_empty() {
            notes.push(format!(
                "{what}: left out {} faulty stretch(es) flagged by the controller (±{:.2} s margin): {}; {n} samples",
                v.len(),
                opt.fault_margin_s,
                list(v)
            ));
        }
    }
    let gyro_pairs = |delta: f64| -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let mut a = Vec::with_capacity(gyro.len());
        let mut r = Vec::with_capacity(gyro.len());
        for g in &gyro {
            if let Some(p) = pred.gyro_at(g.t - delta) {
                a.push(g.omega);
                r.push(p);
            }
        }
        (a, r)
    };
    let mut params = Vec::new();
    let mut cal = HeadCalibration::default();
    let mut push =
        |name: &str, unit: &'static str, e: Estimate, limit: f64, gate: Option<&str>| -> bool {
            let ok = gate.is_none() && e.is_confident(0.5 * limit);
            let note = match gate {
                Some(g) => g.to_string(),
                None if ok => String::new(),
                None => format!(
                    "not excited by this motion: σ {:.3e} > {:.3e} {unit} (half the tolerance)",
                    e.std,
                    0.5 * limit
                ),
            };
            params.push(Parameter {
                name: name.to_string(),
                unit,
                estimate: e,
                determined: ok,
                note,
            });
            ok
        };

    // ---- gyro ------------------------------------------------------------------------
    let (a0, r0) = gyro_pairs(0.0);
    let gyro_residual_before = rms_diff(&a0, &r0);
    let sst = variance_total(&a0);
    // The scan leaves out the direction an unmeasured joint (the platform) moves the gyro
    // in: its motion is not in the reafference and would pull the offset towards whatever
    // lag best matches it (a sensor-frame direction from a first fit at zero offset).
    let m0 = if opt.project_unknown && pred.unknown_imu.iter().any(|u| u.norm() > 0.5) {
        bias_scale::fit_affine(&a0, &r0).map(|f| f.matrix)
    } else {
        None
    };
    if m0.is_some() {
        notes.push(
            "time offsets fitted blind to the directions in which the unmeasured joint moves the gyro and the image (its motion is not in the reafference)".into(),
        );
    }
    let gscan = time_offset::scan(
        |d| match m0 {
            Some(m0) => {
                let (mut a, mut r, mut w) = (Vec::new(), Vec::new(), Vec::new());
                for g in &gyro {
                    if let Some(p) = pred.gyro_at(g.t - d) {
                        let u = m0 * pred.unknown_imu_at(g.t - d);
                        a.push(g.omega);
                        r.push(p);
                        w.push(if u.norm() > 1e-9 { u.normalize() } else { u });
                    }
                }
                bias_scale::projected_ssr(&a, &r, &w)
            }
            None => {
                let (a, r) = gyro_pairs(d);
                let f = bias_scale::fit_affine(&a, &r)?;
                Some((f.residual_rms.map(|x| x * x).sum() * f.n as f64, 3 * f.n))
            }
        },
        -opt.scan_s,
        opt.scan_s,
        opt.step_s,
        12,
    );
    let mut gyro_explained = 0.0;
    let mut gyro_condition = f64::INFINITY;
    let mut rotation_condition = f64::INFINITY;
    let mut gyro_after = gyro_residual_before;
    if let Some(gs) = gscan {
        // Explained by the full (not the scan's projected) fit at the offset found.
        let at = gyro_pairs(gs.offset.value);
        let ssr = bias_scale::fit_affine(&at.0, &at.1).map_or(f64::INFINITY, |f| {
            f.residual_rms.map(|x| x * x).sum() * f.n as f64
        });
        gyro_explained = if sst > 0.0 { 1.0 - ssr / sst } else { 0.0 };
        let gate_owned = (gyro_explained < MIN_EXPLAINED).then(|| {
            format!(
                "the gyro fit explains only {:.0} % of the gyro's variance (< {:.0} %): the motion did not excite the gyro, or the data are noise",
                100.0 * gyro_explained,
                100.0 * MIN_EXPLAINED
            )
        });
        let gate = gate_owned.as_deref();
        let off_ok = push("gyro_time_offset_s", "s", gs.offset, tol.time_s, gate);
        if off_ok {
            cal.gyro_time_offset_s = gs.offset.value;
        }
        let delta = if off_ok { gs.offset.value } else { 0.0 };
        let (a, r) = gyro_pairs(delta);
        if let Some(fit) = bias_scale::fit_affine(&a, &r) {
            gyro_condition = fit.information[0].condition();
            let mut scale = Vector3::repeat(1.0);
            let mut bias = Vector3::zeros();
            for i in 0..3 {
                if push(
                    &format!("gyro_scale[{i}]"),
                    "",
                    fit.scale[i],
                    tol.scale,
                    gate,
                ) {
                    scale[i] = fit.scale[i].value;
                }
                // The bias is the fit's intercept: determined even without motion (at rest).
                if push(
                    &format!("gyro_bias[{i}]"),
                    "rad/s",
                    fit.bias[i],
                    tol.bias_rad_s,
                    None,
                ) {
                    bias[i] = fit.bias[i].value;
                }
            }
            let corrected: Vec<Vector3<f64>> =
                a.iter().map(|x| (x - bias).component_div(&scale)).collect();
            if let Some(rot) = rotation::wahba(&corrected, &r) {
                rotation_condition = rot.information.condition();
                let mount = rot.rotation.inverse();
                let std_deg = rot.std_rad.amax().to_degrees();
                let angle = mount.angle().to_degrees();
                let ok = push(
                    "imu_rotation_deg",
                    "°",
                    Estimate::new(angle, std_deg),
                    tol.rotation_deg,
                    gate,
                );
                if ok {
                    cal.imu_rotation = mount;
                } else if gate.is_none() {
                    let s = rot.std_rad.map(f64::to_degrees);
                    notes.push(format!(
                        "IMU rotation not determined: σ about x, y, z = {:.3}°, {:.3}°, {:.3}° (condition {:.2e}); the motion must turn the head about all three axes",
                        s.x, s.y, s.z, rotation_condition
                    ));
                }
            }
            cal.gyro_bias = bias;
            cal.gyro_scale = scale;
            let corr = super::SensorCorrection::new(&cal, Vec::new());
            let (mut acc, mut n) = (0.0, 0usize);
            for g in &gyro {
                let c = corr.gyro(*g);
                if let Some(p) = pred.gyro_at(c.t) {
                    acc += (c.omega - p).norm_squared();
                    n += 1;
                }
            }
            if n > 0 {
                gyro_after = (acc / (3 * n) as f64).sqrt();
            }
        }
    } else {
        notes.push("no gyro sample overlaps the encoders: the gyro was not calibrated".into());
    }

    // ---- camera ----------------------------------------------------------------------
    let slip_pairs = |delta: f64| -> (Vec<ImageRate>, Vec<ImageRate>) {
        let mut m = Vec::with_capacity(slip.len());
        let mut p = Vec::with_capacity(slip.len());
        for s in &slip {
            if let Some(x) = pred.slip_over(s.t_prev - delta, s.t_next - delta) {
                m.push(s.rate);
                p.push(x);
            }
        }
        (m, p)
    };
    let (m0s, p0) = slip_pairs(0.0);
    let slip_residual_before = rms_rate_diff(&m0s, &p0);
    let slip_sst: f64 = {
        let v: Vec<Vector3<f64>> = m0s.iter().map(|r| Vector3::new(r.u, r.v, 0.0)).collect();
        variance_total(&v)
    };
    let mut slip_explained = 0.0;
    let mut slip_after = slip_residual_before;
    let a0 = if m0.is_some() {
        camera::fit_similarity(&m0s, &p0)
    } else {
        None
    };
    let cscan = time_offset::scan(
        |d| match a0 {
            Some(f0) => {
                let k = f0.focal_length_factor.value;
                let rho = f0.roll_rad.value;
                let (mut m, mut p, mut w) = (Vec::new(), Vec::new(), Vec::new());
                for s in &slip {
                    if let Some(x) = pred.slip_over(s.t_prev - d, s.t_next - d) {
                        let u = pred.unknown_image_at(0.5 * (s.t_prev + s.t_next) - d);
                        let r = super::rotate_rate(ImageRate::new(u.x, u.y), -rho);
                        let n = (r.u * r.u + r.v * r.v).sqrt() * k;
                        m.push(s.rate);
                        p.push(x);
                        w.push(if n > 1e-9 {
                            ImageRate::new(k * r.u / n, k * r.v / n)
                        } else {
                            ImageRate::new(0.0, 0.0)
                        });
                    }
                }
                camera::projected_ssr(&m, &p, &w)
            }
            None => {
                let (m, p) = slip_pairs(d);
                let f = camera::fit_similarity(&m, &p)?;
                Some((f.residual_rms * f.residual_rms * (2 * f.n) as f64, 2 * f.n))
            }
        },
        -opt.scan_s,
        opt.scan_s,
        opt.step_s,
        2,
    );
    if let Some(cs) = cscan {
        let (m, p) = slip_pairs(cs.offset.value);
        let ssr = camera::fit_similarity(&m, &p).map_or(f64::INFINITY, |f| {
            f.residual_rms * f.residual_rms * (2 * f.n) as f64
        });
        slip_explained = if slip_sst > 0.0 {
            1.0 - ssr / slip_sst
        } else {
            0.0
        };
        let gate_owned = (slip_explained < MIN_EXPLAINED).then(|| {
            format!(
                "the slip fit explains only {:.0} % of the slip's variance (< {:.0} %): the motion did not excite the camera, or the data are noise",
                100.0 * slip_explained,
                100.0 * MIN_EXPLAINED
            )
        });
        let gate = gate_owned.as_deref();
        let off_ok = push("camera_time_offset_s", "s", cs.offset, tol.time_s, gate);
        if off_ok {
            cal.camera_time_offset_s = cs.offset.value;
        }
        let delta = if off_ok { cs.offset.value } else { 0.0 };
        let (m, p) = slip_pairs(delta);
        if let Some(fit) = camera::fit_similarity(&m, &p) {
            if push(
                "focal_length_factor",
                "",
                fit.focal_length_factor,
                tol.focal,
                gate,
            ) {
                cal.focal_length_factor = fit.focal_length_factor.value;
            }
            let roll = Estimate::new(
                fit.roll_rad.value.to_degrees(),
                fit.roll_rad.std.to_degrees(),
            );
            if push("camera_roll_deg", "°", roll, tol.roll_deg, gate) {
                cal.camera_roll_rad = fit.roll_rad.value;
            }
            let k = cal.focal_length_factor;
            let (mut acc, mut n) = (0.0, 0usize);
            for s in &slip {
                let c = super::SensorCorrection::new(&cal, Vec::new()).slip(*s);
                if let Some(x) = pred.slip_over(c.t_prev, c.t_next) {
                    acc += (c.rate.u / k - x.u).powi(2) + (c.rate.v / k - x.v).powi(2);
                    n += 1;
                }
            }
            if n > 0 {
                slip_after = (acc / (2 * n) as f64).sqrt();
            }
        }
    } else {
        notes.push("no slip sample overlaps the encoders: the camera was not calibrated".into());
    }
    notes.push(
        "encoder offsets are not estimated (the gyro and the image-centre slip barely depend on them; see docs/calibration.md)".into(),
    );
    Ok(Calibration {
        parameters: params,
        calibration: cal,
        gyro_residual_before,
        gyro_residual_after: gyro_after,
        slip_residual_before,
        slip_residual_after: slip_after,
        gyro_explained,
        slip_explained,
        gyro_condition,
        rotation_condition,
        excluded,
        excluded_gyro,
        excluded_slip,
        excluded_samples,
        used_samples: (gyro.len(), slip.len()),
        notes,
    })
}

fn rms_diff(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return f64::NAN;
    }
    (a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm_squared())
        .sum::<f64>()
        / (3 * n) as f64)
        .sqrt()
}

fn rms_rate_diff(a: &[ImageRate], b: &[ImageRate]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return f64::NAN;
    }
    (a.iter()
        .zip(b)
        .map(|(x, y)| (x.u - y.u).powi(2) + (x.v - y.v).powi(2))
        .sum::<f64>()
        / (2 * n) as f64)
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::motion::calibration_motion;
    use crate::calibration::rotate_rate;
    use crate::rng::Rng;
    use nalgebra::{Unit, UnitQuaternion};

    /// A synthetic recording of the calibration motion on ARMAR-III with known errors:
    /// encoders at 100 Hz, gyro at 100 Hz with noise, slip at 30 Hz with noise; a fault
    /// (garbage gyro and slip) in `[fault_t, fault_t + 1]` if given.
    fn recording(
        truth: &HeadCalibration,
        noise: f64,
        fault: Option<f64>,
        still: bool,
    ) -> (Robot, Recording) {
        let robot = Robot::load("armar3").unwrap();
        let q0 = vec![0.0; robot.nq()];
        let m = calibration_motion(&robot, &q0, 16.0).unwrap();
        let idx: Vec<usize> = m
            .joints
            .iter()
            .map(|n| robot.model.q_index(n).unwrap())
            .collect();
        let q_at = |t: f64| -> Vec<f64> {
            let mut q = q0.clone();
            if still {
                return q;
            }
            for (j, &qi) in idx.iter().enumerate() {
                q[qi] += time_offset::interpolate(&m.times, &m.values[j], t, 1.0).unwrap_or(0.0);
            }
            q
        };
        let mut fm = ForwardModel::new(&robot);
        let mut truth_at = |t: f64| {
            let h = 1e-4;
            let (a, b) = (q_at(t - h), q_at(t + h));
            let qd: Vec<f64> = a.iter().zip(&b).map(|(x, y)| (y - x) / (2.0 * h)).collect();
            fm.predict(&robot, &q_at(t), &qd, 2.0).unwrap()
        };
        let mut rng = Rng::new(99);
        let mut rec = Recording {
            depth_m: 2.0,
            ..Recording::default()
        };
        for k in 0..1600 {
            let t = k as f64 * 0.01;
            rec.encoder_t.push(t);
            rec.encoder_q.push(q_at(t));
        }
        let bad = |t: f64| fault.is_some_and(|f| t >= f && t <= f + 1.0);
        for k in 5..1595 {
            let t = k as f64 * 0.01;
            let w = truth_at(t).gyro;
            let mut a = (truth.imu_rotation.inverse() * w).component_mul(&truth.gyro_scale)
                + truth.gyro_bias
                + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * noise;
            if bad(t) {
                a = Vector3::new(3.0, -2.0, 1.0);
            }
            rec.gyro.push(GyroSample {
                t: t + truth.gyro_time_offset_s,
                omega: a,
            });
        }
        for k in 2..475 {
            let (t0, t1) = ((k - 1) as f64 / 30.0, k as f64 / 30.0);
            let mut p = Vector3::zeros();
            for i in 0..20 {
                let s = truth_at(t0 + (t1 - t0) * (i as f64 + 0.5) / 20.0).slip;
                p += Vector3::new(s.u, s.v, 0.0) / 20.0;
            }
            let r = rotate_rate(ImageRate::new(p.x, p.y), -truth.camera_roll_rad);
            let k_f = truth.focal_length_factor;
            let mut rate = ImageRate::new(
                k_f * r.u + noise * rng.normal(),
                k_f * r.v + noise * rng.normal(),
            );
            if bad(t1) {
                rate = ImageRate::new(2.0, 2.0);
            }
            let d = truth.camera_time_offset_s;
            rec.slip.push(SlipSample {
                t_prev: t0 + d,
                t_next: t1 + d,
                rate,
                confidence: 1.0,
                window_mean: None,
            });
        }
        if let Some(f) = fault {
            rec.faulty.push((f + 0.1, f + 0.9));
        }
        (robot, rec)
    }

    fn truth() -> HeadCalibration {
        HeadCalibration {
            imu_rotation: UnitQuaternion::from_axis_angle(
                &Unit::new_normalize(Vector3::new(1.0, 1.0, 0.5)),
                10f64.to_radians(),
            ),
            gyro_bias: Vector3::new(0.01, -0.005, 0.003),
            gyro_scale: Vector3::new(1.03, 0.98, 1.01),
            gyro_time_offset_s: 0.0123,
            camera_time_offset_s: 0.04,
            camera_roll_rad: 2f64.to_radians(),
            focal_length_factor: 1.15,
            encoder_offsets: Vec::new(),
        }
    }

    fn check(c: &Calibration, t: &HeadCalibration) {
        let e = &c.calibration;
        assert!(
            c.parameters.iter().all(|p| p.determined),
            "{:#?}",
            c.parameters
        );
        assert!(e.imu_rotation.angle_to(&t.imu_rotation).to_degrees() < 0.5);
        assert!(
            (e.gyro_bias - t.gyro_bias).amax() < 1e-3,
            "{:?}",
            e.gyro_bias
        );
        assert!(
            (e.gyro_scale - t.gyro_scale).amax() < 0.01,
            "{:?}",
            e.gyro_scale
        );
        assert!((e.gyro_time_offset_s - t.gyro_time_offset_s).abs() < 0.002);
        assert!((e.camera_time_offset_s - t.camera_time_offset_s).abs() < 0.002);
        assert!(
            (e.focal_length_factor - t.focal_length_factor).abs() < 0.01 * t.focal_length_factor
        );
        assert!((e.camera_roll_rad - t.camera_roll_rad).abs().to_degrees() < 0.5);
        assert!(c.gyro_residual_after < 0.3 * c.gyro_residual_before);
        assert!(c.slip_residual_after < 0.3 * c.slip_residual_before);
    }

    #[test]
    fn recovers_every_parameter_of_a_synthetic_recording() {
        let t = truth();
        let (robot, rec) = recording(&t, 2e-3, None, false);
        let c = calibrate(&robot, &rec, &Options::default()).unwrap();
        check(&c, &t);
        assert!(c.excluded.is_empty());
    }

    #[test]
    fn a_faulty_stretch_is_left_out_and_said() {
        let t = truth();
        let (robot, rec) = recording(&t, 2e-3, Some(6.0), false);
        let c = calibrate(&robot, &rec, &Options::default()).unwrap();
        check(&c, &t);
        assert_eq!(c.excluded.len(), 1);
        assert!(
            c.excluded_samples.0 >= 100 && c.notes[0].contains("gyro: left out"),
            "{:?}",
            c.notes
        );
    }

    #[test]
    fn no_motion_determines_only_the_bias() {
        let t = truth();
        let (robot, rec) = recording(&t, 2e-3, None, true);
        let c = calibrate(&robot, &rec, &Options::default()).unwrap();
        for p in &c.parameters {
            assert_eq!(p.determined, p.name.starts_with("gyro_bias"), "{p:#?}");
            if !p.determined {
                assert!(!p.note.is_empty());
            }
        }
        assert!((c.calibration.gyro_bias - t.gyro_bias).amax() < 1e-3);
        assert_eq!(c.calibration.imu_rotation, UnitQuaternion::identity());
    }

    #[test]
    fn pure_noise_determines_nothing() {
        let t = truth();
        let (robot, mut rec) = recording(&t, 2e-3, None, false);
        let mut rng = Rng::new(4);
        for g in &mut rec.gyro {
            g.omega = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.3;
        }
        for s in &mut rec.slip {
            s.rate = ImageRate::new(0.3 * rng.normal(), 0.3 * rng.normal());
        }
        let c = calibrate(&robot, &rec, &Options::default()).unwrap();
        assert!(
            c.parameters.iter().all(|p| !p.determined),
            "{:#?}",
            c.parameters
        );
        assert!(
            c.gyro_explained < MIN_EXPLAINED && c.slip_explained < MIN_EXPLAINED,
            "{} {}",
            c.gyro_explained,
            c.slip_explained
        );
    }
}
