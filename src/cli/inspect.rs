//! `gazestab inspect`: the joint table of a robot and every link's pose and velocity.

use gazestab::kinematics::{forward_velocities, Data};
use gazestab::model::JointType;
use gazestab::robot::{Robot, Role};
use serde_json::{json, Map, Value};

/// Arguments of `gazestab inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    #[command(flatten)]
    pub robot: super::args::RobotArg,
    /// Joint positions, e.g. `--q Hip_Yaw=0.3,Eye_Left=-0.1` (rad or m); others are 0.
    #[arg(long, value_delimiter = ',')]
    pub q: Vec<String>,
    /// Joint velocities, e.g. `--qdot Hip_Yaw=0.5` (rad/s or m/s); others are 0.
    #[arg(long, value_delimiter = ',')]
    pub qdot: Vec<String>,
    /// Print exactly one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// Parses `NAME=VALUE` items into a joint vector of the robot's `q` order.
pub fn parse_joint_values(robot: &Robot, items: &[String], flag: &str) -> Result<Vec<f64>, String> {
    let mut v = vec![0.0; robot.nq()];
    for item in items.iter().filter(|s| !s.trim().is_empty()) {
        let Some((name, value)) = item.split_once('=') else {
            return Err(format!("{flag} '{item}': expected JOINT=VALUE"));
        };
        let name = name.trim();
        let Some(qi) = robot.model.q_index(name) else {
            let names: Vec<&str> = robot.model.q_names().collect();
            return Err(format!(
                "{flag} '{item}': robot '{}' has no movable joint '{name}'; valid names: {}",
                robot.name,
                names.join(", ")
            ));
        };
        let x: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("{flag} '{item}': '{}' is not a number", value.trim()))?;
        if !x.is_finite() {
            return Err(format!("{flag} '{item}': value must be finite"));
        }
        v[qi] = x;
    }
    Ok(v)
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// Runs `gazestab inspect`.
pub fn run(args: InspectArgs) -> Result<(), String> {
    let robot = args.robot.load()?;
    let q = parse_joint_values(&robot, &args.q, "--q")?;
    let qd = parse_joint_values(&robot, &args.qdot, "--qdot")?;
    let model = &robot.model;
    let mut data = Data::new(model);
    forward_velocities(model, &mut data, &q, &qd).map_err(|e| e.to_string())?;

    let role_of = |ji: usize| -> &'static str {
        match model.joints[ji].q_index {
            None => "fixed",
            Some(qi) => robot.joints[qi].role.as_str(),
        }
    };
    if args.json {
        let joints: Vec<Value> = model
            .joints
            .iter()
            .enumerate()
            .map(|(ji, j)| {
                let info = j.q_index.map(|qi| &robot.joints[qi]);
                json!({
                    "name": j.name,
                    "type": j.kind.as_str(),
                    "role": role_of(ji),
                    "controlled": info.is_some_and(|i| i.controlled),
                    "lower": finite_or_null(j.lower),
                    "upper": finite_or_null(j.upper),
                    "velocity_limit": info.map_or(Value::Null, |i| finite_or_null(i.velocity_limit)),
                    "acceleration_limit": info.map_or(Value::Null, |i| finite_or_null(i.acceleration_limit)),
                })
            })
            .collect();
        let mut links = Map::new();
        for (li, link) in model.links.iter().enumerate() {
            let pose = &data.link_pose[li];
            let r = pose.rotation.to_rotation_matrix();
            let m = r.matrix();
            let t = pose.translation.vector;
            let v = data.link_linear_velocity[li];
            let w = data.link_angular_velocity[li];
            links.insert(
                link.name.clone(),
                json!({
                    "translation": [t.x, t.y, t.z],
                    "rotation": [[m[(0,0)], m[(0,1)], m[(0,2)]], [m[(1,0)], m[(1,1)], m[(1,2)]], [m[(2,0)], m[(2,1)], m[(2,2)]]],
                    "linear_velocity": [v.x, v.y, v.z],
                    "angular_velocity": [w.x, w.y, w.z],
                }),
            );
        }
        let out = json!({"robot": robot.name, "joints": joints, "links": links});
        println!("{out}");
        return Ok(());
    }

    println!(
        "robot '{}': {} links, {} joints, {} joint variables",
        robot.name,
        model.links.len(),
        model.joints.len(),
        model.nq()
    );
    println!(
        "camera '{}' {}×{} fx {:.2} px at {} Hz; IMU '{}' at {} Hz",
        model.links[robot.camera_link].name,
        robot.intrinsics.width,
        robot.intrinsics.height,
        robot.intrinsics.fx,
        robot.camera_rate_hz,
        model.links[robot.imu_link].name,
        robot.imu_rate_hz
    );
    println!();
    println!(
        "{:<22} {:<10} {:<21} {:<10} {:>8} {:>8} {:>9} {:>9} {:>8}",
        "joint", "type", "role", "control", "lower", "upper", "vel.lim", "acc.lim", "q"
    );
    let num = |x: f64| {
        if x.is_finite() {
            format!("{x:.3}")
        } else {
            "-".into()
        }
    };
    for (ji, j) in model.joints.iter().enumerate() {
        let info = j.q_index.map(|qi| &robot.joints[qi]);
        let control = match info {
            None => "",
            Some(i) if i.controlled => "controlled",
            Some(i) if matches!(i.role, Role::UnknownPerturbation | Role::KnownPerturbation) => {
                "perturbs"
            }
            Some(_) => "held",
        };
        println!(
            "{:<22} {:<10} {:<21} {:<10} {:>8} {:>8} {:>9} {:>9} {:>8}",
            j.name,
            j.kind.as_str(),
            role_of(ji),
            control,
            if j.kind == JointType::Fixed {
                String::new()
            } else {
                num(j.lower)
            },
            if j.kind == JointType::Fixed {
                String::new()
            } else {
                num(j.upper)
            },
            info.map_or(String::new(), |i| num(i.velocity_limit)),
            info.map_or(String::new(), |i| num(i.acceleration_limit)),
            j.q_index
                .map_or(String::new(), |qi| format!("{:.4}", q[qi])),
        );
    }
    println!();
    println!(
        "{:<22} {:>27} {:>24} {:>27} {:>27}",
        "link (world frame)",
        "translation (m)",
        "rpy (rad)",
        "linear velocity (m/s)",
        "angular velocity (rad/s)"
    );
    for (li, link) in model.links.iter().enumerate() {
        let pose = &data.link_pose[li];
        let t = pose.translation.vector;
        let (r, p, y) = pose.rotation.euler_angles();
        let v = data.link_linear_velocity[li];
        let w = data.link_angular_velocity[li];
        println!(
            "{:<22} {:>8.4} {:>8.4} {:>8.4}   {:>7.4} {:>7.4} {:>7.4}   {:>8.4} {:>8.4} {:>8.4}   {:>8.4} {:>8.4} {:>8.4}",
            link.name, t.x, t.y, t.z, r, p, y, v.x, v.y, v.z, w.x, w.y, w.z
        );
    }
    Ok(())
}
