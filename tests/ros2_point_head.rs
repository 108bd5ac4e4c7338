//! The `control_msgs/action/PointHead` server of `gazestab ros2`, driven by a ros2-client
//! action client in this test, with `gazestab sim --ros2` as the robot (a still robot, the
//! TV ahead), over loopback DDS in a fresh network namespace when permitted. Both run on
//! simulated time (`--publish-clock`, `--use-sim-time`, the sim waiting for each command), so
//! that a loaded machine slows the pair down instead of making its samples stale; goal
//! durations are then simulated seconds, never more than wall seconds:
//!
//! * a reachable goal (given in the root link's frame): accepted, feedback
//!   `pointing_angle_error` falling from the initial angle to within the tolerance,
//!   SUCCEEDED, not before `min_duration`;
//! * an unreachable goal (behind the head): ABORTED at once;
//! * preemption: a slow goal ended CANCELED by a new goal, which succeeds;
//! * cancel: a slow goal canceled on request (listed in the answer), CANCELED.

mod ros2_util;

use gazestab::robot::Robot;
use gazestab::ros2::msg::{Header, Point, PointStamped, RosDuration, Time};
use gazestab::ros2::point_head::{PointHeadFeedback, PointHeadGoal, PointHeadResult};
use ros2_client::action::{ActionClientQosPolicies, GoalId, GoalStatusEnum};
use ros2_client::dds::{Context, ContextOptions, ServiceMapping};
use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};
use ros2_client::{ActionTypeName, Name, NodeName, NodeOptions};
use ros2_util::*;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

type Client = ros2_client::action::ActionClient<PointHeadGoal, PointHeadResult, PointHeadFeedback>;

const TOLERANCE: f64 = 0.01;

fn qos(latched: bool, depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        })
        .durability(if latched {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast { depth })
}

fn goal(frame: &str, x: f64, y: f64, z: f64, min_s: i32, max_velocity: f64) -> PointHeadGoal {
    PointHeadGoal {
        target: PointStamped {
            header: Header {
                stamp: Time::default(),
                frame_id: frame.into(),
            },
            point: Point { x, y, z },
        },
        min_duration: RosDuration {
            sec: min_s,
            nanosec: 0,
        },
        max_velocity,
        ..PointHeadGoal::default()
    }
}

/// Sends a goal and waits for its acceptance (resent once if the first request was lost to
/// discovery).
fn send(client: &Client, g: &PointHeadGoal) -> GoalId {
    for _ in 0..3 {
        let (req, id) = client.send_goal(g.clone()).expect("send goal");
        let end = Instant::now() + Duration::from_secs(3);
        while Instant::now() < end {
            if let Ok(Some(r)) = client.receive_goal_response(req) {
                assert!(r.accepted, "goal not accepted");
                return id;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    panic!("no answer to the goal request");
}

/// Waits for a goal's result, collecting its feedback on the way.
fn result(client: &Client, id: GoalId, timeout_s: f64) -> (GoalStatusEnum, Vec<f64>, f64) {
    let start = Instant::now();
    let req = client.request_result(id).expect("request result");
    let mut feedback = Vec::new();
    while start.elapsed().as_secs_f64() < timeout_s {
        while let Ok(Some(f)) = client.receive_feedback(id) {
            feedback.push(f.pointing_angle_error);
        }
        if let Ok(Some((status, _))) = client.receive_result(req) {
            while let Ok(Some(f)) = client.receive_feedback(id) {
                feedback.push(f.pointing_angle_error);
            }
            return (status, feedback, start.elapsed().as_secs_f64());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("no result for goal {id:?} within {timeout_s} s (feedback {feedback:?})");
}

struct Killed(Vec<Child>);
impl Drop for Killed {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

#[test]
fn point_head_goals_succeed_abort_preempt_and_cancel() {
    if let Place::Done = in_netns(
        "point_head_goals_succeed_abort_preempt_and_cancel",
        Duration::from_secs(170),
    ) {
        return;
    }
    let robot = Robot::load("armar3").unwrap();
    let root = robot.model.links[0].name.clone();
    let bin = env!("CARGO_BIN_EXE_gazestab");
    let dir = std::env::temp_dir().join(format!("gazestab-ros2-pointhead-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A still robot before the TV: no perturbation.
    std::fs::write(
        dir.join("still.toml"),
        "name = \"still\"\ndescription = \"no perturbation\"\nrobot = \"armar3\"\n\
         duration_s = 40.0\nseed = 1\ncontrol_rate_hz = 100.0\nservo_tau_s = 0.025\n",
    )
    .unwrap();
    // The IK follows targets (kp > 0); the slip at a quarter resolution (cheap).
    std::fs::write(
        dir.join("node.toml"),
        format!("[controller]\nkp = 4.0\n[slip]\ndownscale = 4\n[point_head]\ntolerance_rad = {TOLERANCE}\n"),
    )
    .unwrap();
    let domain = private_domain();
    let d = domain.to_string();
    let log = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
    let node = Command::new(bin)
        .args([
            "ros2",
            "--use-sim-time",
            "--domain-id",
            &d,
            "--duration",
            "120",
        ])
        .arg("--config")
        .arg(dir.join("node.toml"))
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(log("node.log"))
        .spawn()
        .unwrap();
    let sim = Command::new(bin)
        .args([
            "sim",
            "--ros2",
            "--images",
            "texture",
            "--wait",
            "20",
            "--domain-id",
            &d,
            "--publish-clock",
            "--command-grace",
            "0.02",
        ])
        .arg("--scenario")
        .arg(dir.join("still.toml"))
        .stdout(Stdio::null())
        .stderr(log("sim.log"))
        .spawn()
        .unwrap();
    let _children = Killed(vec![node, sim]);
    let logs = || {
        format!(
            "node:\n{}\nsim:\n{}",
            std::fs::read_to_string(dir.join("node.log")).unwrap_or_default(),
            std::fs::read_to_string(dir.join("sim.log")).unwrap_or_default()
        )
    };

    let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/", "point_head_client").unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    let q = qos(false, 10);
    let client: Client = node
        .create_action_client(
            ServiceMapping::Enhanced,
            &Name::new("/head_controller", "point_head_action").unwrap(),
            &ActionTypeName::new("control_msgs", "PointHead"),
            ActionClientQosPolicies {
                goal_service: q.clone(),
                result_service: q.clone(),
                cancel_service: q.clone(),
                feedback_subscription: q,
                status_subscription: qos(true, 1),
            },
        )
        .unwrap();
    // Let the sim start and the head settle on the TV (the sim's first target).
    std::thread::sleep(Duration::from_secs(3));

    // 1. Reachable, in the root link's frame: 0.3 m beside the TV's centre, 2.2 m ahead.
    let g = goal(&root, 2.2, 0.3, 1.5, 1, 0.5);
    let id = send(&client, &g);
    let (status, fb, took) = result(&client, id, 40.0);
    println!(
        "reachable goal: {status:?} after {took:.2} s, {} feedback messages, error {:.4} → {:.4} rad",
        fb.len(),
        fb.first().copied().unwrap_or(f64::NAN),
        fb.last().copied().unwrap_or(f64::NAN)
    );
    assert_eq!(status, GoalStatusEnum::Succeeded, "{}", logs());
    // min_duration (1 s) is simulated time. A sim that fell behind its real-time schedule
    // catches up, so over one goal simulated time may run a little ahead of the wall clock
    // (seen: 0.99 s of wall time for the 1 s goal on a loaded machine): 0.1 s of slack.
    assert!(
        took >= 0.9,
        "succeeded before min_duration: {took} s (wall)"
    );
    assert!(fb.len() >= 5, "feedback {fb:?}");
    assert!(fb[0] > 0.05, "the first error is the shift's angle: {fb:?}");
    assert!(*fb.last().unwrap() <= TOLERANCE, "{fb:?}");

    // 2. Behind the head: aborted at once.
    let id = send(&client, &goal("", -2.0, 0.0, 1.6, 0, 0.0));
    let (status, _, took) = result(&client, id, 10.0);
    println!("behind the head: {status:?} after {took:.2} s");
    assert_eq!(status, GoalStatusEnum::Aborted, "{}", logs());
    assert!(took < 3.0, "{took} s");

    // 3. Preemption: a slow goal (0.02 rad/s) is replaced by a new one.
    let slow = send(&client, &goal("", 2.2, -0.3, 1.6, 0, 0.02));
    std::thread::sleep(Duration::from_millis(500));
    let fast = send(&client, &goal("", 2.2, 0.0, 1.6, 0, 0.0));
    let (status, _, _) = result(&client, slow, 10.0);
    println!("preempted goal: {status:?}");
    assert_eq!(status, GoalStatusEnum::Canceled, "{}", logs());
    let (status, fb, took) = result(&client, fast, 40.0);
    println!(
        "preempting goal: {status:?} after {took:.2} s, final error {:?}",
        fb.last()
    );
    assert_eq!(status, GoalStatusEnum::Succeeded, "{}", logs());

    // 4. Cancel.
    let slow = send(&client, &goal("", 2.2, 0.3, 1.6, 0, 0.02));
    std::thread::sleep(Duration::from_millis(300));
    let req = client.cancel_goal(slow).unwrap();
    let end = Instant::now() + Duration::from_secs(10);
    let answer = loop {
        if let Ok(Some(a)) = client.receive_cancel_response(req) {
            break a;
        }
        assert!(Instant::now() < end, "no answer to the cancel request");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(
        answer.goals_canceling.iter().any(|g| g.goal_id == slow),
        "{answer:?}"
    );
    let (status, _, _) = result(&client, slow, 10.0);
    println!("canceled goal: {status:?}");
    assert_eq!(status, GoalStatusEnum::Canceled, "{}", logs());
    let _ = std::fs::remove_dir_all(&dir);
}
