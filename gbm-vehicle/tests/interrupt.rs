//! Signals during a run of the experiment binary: a kill at any moment
//! leaves only complete files under their final names, SIGINT and SIGTERM
//! end the run cleanly with the shell's code, and an interrupted training
//! saves the weights it reached and its state, from which `--resume` ends
//! where an uninterrupted run does.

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
        &[
            "paper",
            "--threshold",
            "0.001",
            "--max-stage-iterations",
            "100000",
        ],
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

#[test]
fn a_resumed_training_ends_with_the_weights_of_an_uninterrupted_one() {
    // About 1500 steps (stages stall at d_t = 0.6 m and end at 800 steps).
    let args = [
        "paper",
        "--threshold",
        "0.6",
        "--max-stage-iterations",
        "800",
    ];
    let whole = scratch("resume-whole");
    let output = spawn(&whole, &args).wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(0));
    // Interrupted once the training has taken some steps ...
    let dir = scratch("resume-interrupted");
    let mut child = spawn(&dir, &args);
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        assert_ne!(stdout.read_line(&mut line).unwrap(), 0, "no training step");
        let step = line.trim_start().strip_prefix("step").map(|rest| {
            let n: String = rest
                .trim_start()
                .chars()
                .take_while(char::is_ascii_digit)
                .collect();
            n.parse::<usize>().unwrap()
        });
        if step.is_some_and(|s| s > 0) {
            break;
        }
    }
    send(&child, "INT");
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut rest).unwrap();
    assert_eq!(child.wait_with_output().unwrap().status.code(), Some(130));
    assert!(rest.contains("training interrupted after "), "{rest}");
    assert!(dir.join("training-checkpoint.json").exists());
    // ... and resumed: the same weights, bit for bit.
    let resumed = spawn(&dir, &[&args[..], &["--resume"]].concat())
        .wait_with_output()
        .unwrap();
    assert_eq!(
        resumed.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let weights = |d: &std::path::Path| std::fs::read(d.join("theta-trained.json")).unwrap();
    assert_eq!(weights(&dir), weights(&whole));
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&whole).unwrap();
}
