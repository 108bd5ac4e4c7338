//! Helpers of the ROS 2 tests: run a command (or this very test) inside a fresh network
//! namespace that has only `lo` (multicast routed to it, as DDS discovery needs), with a
//! hard timeout; fall back to plain loopback with a private DDS domain when namespaces are
//! not permitted.

#![allow(dead_code)]

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Set in the environment of a test re-run inside its namespace.
pub const IN_NETNS: &str = "GAZESTAB_TEST_IN_NETNS";

/// The shell commands that prepare `lo` inside a fresh namespace.
pub const LO_SETUP: &str =
    "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo";

/// True if `unshare -n` with the loopback set-up works here (root or user namespaces).
pub fn netns_available() -> bool {
    Command::new("unshare")
        .args(["-n", "bash", "-c", LO_SETUP])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// True if real-time scheduling (`chrt -f`) is permitted.
pub fn chrt_available() -> bool {
    Command::new("chrt")
        .args(["-f", "10", "true"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// A DDS domain for this test process, so that concurrent runs on plain loopback do not
/// meet: 100 + pid mod 100.
pub fn private_domain() -> u16 {
    100 + (std::process::id() % 100) as u16
}

/// Output of a bounded child.
pub struct Finished {
    /// Exit status success (false on timeout).
    pub success: bool,
    /// True if it was killed by the timeout.
    pub timed_out: bool,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

/// Runs `cmd` with a hard timeout: on expiry the whole process group is killed.
pub fn run_bounded(mut cmd: Command, timeout: Duration) -> Finished {
    use std::os::unix::process::CommandExt;
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    cmd.process_group(0);
    let mut child = cmd.spawn().expect("spawn");
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let end = Instant::now() + timeout;
    let mut timed_out = false;
    let status = loop {
        if let Ok(Some(s)) = child.try_wait() {
            break Some(s);
        }
        if Instant::now() > end {
            timed_out = true;
            // Kill the child's whole process group (the child and what it started).
            let _ = Command::new("kill")
                .args(["-KILL", "--", &format!("-{}", child.id())])
                .status();
            let _ = child.kill();
            break child.wait().ok();
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    Finished {
        success: !timed_out && status.is_some_and(|s| s.success()),
        timed_out,
        stdout: t_out.join().unwrap_or_default(),
        stderr: t_err.join().unwrap_or_default(),
    }
}

/// Where a networked test body should run.
pub enum Place {
    /// We are inside the namespace: run the body.
    Here,
    /// The body ran in a namespace in a child process, which passed.
    Done,
}

/// Re-runs the test `name` of this test binary inside a fresh network namespace (if
/// permitted) and returns `Done` after checking it passed; inside the namespace, or when
/// namespaces are not permitted (printed), returns `Here`.
pub fn in_netns(name: &str, timeout: Duration) -> Place {
    if std::env::var_os(IN_NETNS).is_some() {
        return Place::Here;
    }
    if !netns_available() {
        eprintln!(
            "{name}: `unshare -n` is not permitted here; running on plain loopback with DDS domain {}",
            private_domain()
        );
        return Place::Here;
    }
    let exe = std::env::current_exe().expect("test binary");
    let mut cmd = Command::new("unshare");
    cmd.args(["-n", "bash", "-c"])
        .arg(format!(
            "{LO_SETUP} && exec \"$0\" \"$1\" --exact --nocapture --test-threads 1"
        ))
        .arg(exe)
        .arg(name)
        .env(IN_NETNS, "1");
    let f = run_bounded(cmd, timeout);
    print!("{}", f.stdout);
    eprint!("{}", f.stderr);
    assert!(
        !f.timed_out,
        "{name}: timed out after {timeout:?} in its network namespace"
    );
    assert!(f.success, "{name}: failed in its network namespace");
    assert!(
        f.stdout.contains("1 passed"),
        "{name}: the namespaced run did not run the test"
    );
    Place::Done
}
