//! Signals during a run of the experiment binary: a kill at any moment
//! leaves only complete files under their final names, SIGINT and SIGTERM
//! end the run cleanly with the shell's code, and an interrupted training
//! saves the weights it reached.

mod common;

use common::binary::{SHORT_RUN, assert_complete, names, scratch, spawn};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command};
use std::time::Duration;

/// Sends `signal` (`TERM`, `INT`, `KILL`) to `child`, by the shell's
/// built-in `kill`.
fn send(child: &Child, signal: &str) {
    let status = Command::new("sh")
        .arg("-c")
        .arg(format!("kill -s {signal} {}", child.id()))
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn a_signal_at_any_moment_leaves_only_complete_files() {
    // The signals fall all over a short run (a few 100 ms).
    let signals = ["TERM", "INT", "KILL"];
    let cases = (0..18).map(|k| (signals[k % 3], 25 * k as u64));
    for (k, (signal, delay)) in cases.into_iter().enumerate() {
        let dir = scratch(&format!("signal-{k}"));
        let child = spawn(&dir, &SHORT_RUN);
        std::thread::sleep(Duration::from_millis(delay));
        send(&child, signal);
        let output = child.wait_with_output().unwrap();
        let message = String::from_utf8_lossy(&output.stderr);
        let case = format!(
            "SIG{signal} after {delay} ms: {:?} {message}",
            output.status
        );
        let temporary = assert_complete(&dir);
        match output.status.code() {
            // Finished before the signal came.
            Some(0) => assert!(temporary.is_empty(), "{case}"),
            // Killed outright, perhaps in the middle of a write, whose
            // temporary file stays (under its own name).
            None if signal == "KILL" => {}
            // Killed before the handlers were installed: before any work.
            None => assert!(names(&dir).is_empty(), "{case}"),
            code => {
                let number = if signal == "INT" { 2 } else { 15 };
                assert_eq!(code, Some(128 + number), "{case}");
                assert!(
                    message.contains(&format!("gbm-vehicle: interrupted by SIG{signal}; ")),
                    "{case}"
                );
                assert!(temporary.is_empty(), "{case}: {temporary:?}");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn an_interrupted_training_saves_the_weights_it_reached() {
    // A training that would go on for a long time: d_t = 1 mm.
    let dir = scratch("interrupted-training");
    let mut child = spawn(
        &dir,
        &["--threshold", "0.001", "--max-stage-iterations", "100000"],
    );
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    while !line.trim_start().starts_with("step") {
        line.clear();
        assert_ne!(stdout.read_line(&mut line).unwrap(), 0, "no training step");
    }
    send(&child, "INT");
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut rest).unwrap();
    let output = child.wait_with_output().unwrap();
    let message = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{message}");
    let checkpoint = dir.join("theta-checkpoint.json");
    assert!(
        rest.contains("training interrupted after ")
            && rest.contains(&checkpoint.display().to_string()),
        "{rest}"
    );
    assert!(
        message.starts_with("gbm-vehicle: interrupted by SIGINT; "),
        "{message}"
    );
    assert!(message.contains("run the same command again"), "{message}");
    assert!(rest.contains("with --resume to continue"), "{rest}");
    // The reference CSVs, the weights reached and the training state; nothing else.
    let temporary = assert_complete(&dir);
    assert!(temporary.is_empty());
    assert_eq!(
        names(&dir),
        [
            "p1.csv",
            "p2.csv",
            "p3.csv",
            "p4.csv",
            "theta-checkpoint.json",
            "training-checkpoint.json"
        ]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
