//! `gazestab ros2` stops on SIGINT (Ctrl-C) and SIGTERM within a control tick or so, publishes
//! its zero velocity command and exits successfully.

mod ros2_util;

use ros2_util::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn the_node_stops_cleanly_on_sigint_and_sigterm() {
    let bin = env!("CARGO_BIN_EXE_gazestab");
    for signal in ["INT", "TERM"] {
        let mut child = Command::new(bin)
            .args(["ros2", "--domain-id", &private_domain().to_string()])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Long enough to be in the control loop (DDS set-up takes well under a second).
        std::thread::sleep(Duration::from_millis(1500));
        let sent = Instant::now();
        let kill = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if sent.elapsed() > Duration::from_secs(10) {
                let _ = child.kill();
                panic!("SIG{signal}: the node did not stop within 10 s");
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let stopped_in = sent.elapsed();
        let mut err = String::new();
        use std::io::Read;
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        println!("SIG{signal}: stopped in {stopped_in:?}\n{err}");
        assert!(status.success(), "SIG{signal}: exit status {status}\n{err}");
        assert!(err.contains("zero velocity command sent"), "{err}");
        assert!(err.contains("stopped by signal"), "{err}");
    }
}
