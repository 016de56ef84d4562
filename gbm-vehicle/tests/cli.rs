//! The experiment binary's command line and files: arguments out of range
//! are refused before any work with what is allowed, every I/O error names
//! its file, a full disk leaves no partial file, a closed standard output
//! ends the run quietly, and the trained weights load back.

mod common;

use common::binary::{SHORT_RUN, assert_complete, gbm_vehicle, names, scratch, spawn};
use gbm_vehicle::Maneuver;
use gbm_vehicle::components::ComponentVehicle;
use gbm_vehicle::grey_box::{SLOT, paper_network, simulation};
use gbm_vehicle::training::{TrainingSetup, train_paper_network};
use modia_runtime::Slot;
use std::ops::ControlFlow;
use std::process::{Command, Output};

/// Runs the binary with `args` and the out folder `out`.
fn run(out: &std::path::Path, args: &[&str]) -> Output {
    gbm_vehicle()
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Asserts that the run failed (code 1) with the message that `path`
/// cannot be written, for `reason`.
fn assert_cannot_write(output: &Output, path: &std::path::Path, reason: &str) {
    let message = stderr(output);
    assert_eq!(output.status.code(), Some(1), "{message}");
    assert_eq!(
        message,
        format!("gbm-vehicle: cannot write {}: {reason}\n", path.display())
    );
}

#[test]
fn arguments_out_of_range_are_refused_before_any_work() {
    let dir = scratch("ranges");
    let out = dir.join("out");
    let positive = "must be a finite number greater than 0";
    let cases = [
        ("--threshold", "-1", positive),
        ("--threshold", "0", positive),
        ("--threshold", "NaN", positive),
        ("--threshold", "inf", positive),
        ("--threshold", "1.5m", "is not a number"),
        ("--learning-rate", "-0.01", positive),
        ("--learning-rate", "nan", positive),
        ("--checkpoints", "0", "must be a whole number from 1 to 32"),
        ("--checkpoints", "33", "must be a whole number from 1 to 32"),
        ("--checkpoints", "-3", "must be a whole number from 1 to 32"),
        (
            "--max-stage-iterations",
            "0",
            "must be a whole number of at least 1",
        ),
        (
            "--max-stage-iterations",
            "-5",
            "must be a whole number of at least 1",
        ),
        ("--rtol", "0", positive),
        ("--atol", "-1", positive),
        ("--seeds", "4-0", "must be a range of seeds such as 0-4"),
        ("--seeds", "a-b", "must be a range of seeds such as 0-4"),
        (
            "--variant",
            "g",
            "there is no variant `g`; the variants are a, b, c, d, e, f",
        ),
    ];
    for (flag, value, allowed) in cases {
        // `simulate` (or `train`, which takes `--variant`) too: the checks
        // do not depend on what is run.
        let command = if flag == "--variant" {
            "train"
        } else {
            "simulate"
        };
        let output = run(&out, &[command, flag, value]);
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{flag} {value}: {message}");
        let expected = format!("invalid value '{value}' for '{flag} <");
        assert!(
            message.contains(&expected) && message.contains(allowed),
            "{flag} {value}: {message}"
        );
        assert!(output.stdout.is_empty(), "{flag} {value}: work was done");
        assert!(!out.exists(), "{flag} {value}: the out folder was made");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_out_folder_that_cannot_be_made_is_refused_before_any_work() {
    let dir = scratch("out-is-a-file");
    let out = dir.join("out");
    std::fs::write(&out, "not a folder").unwrap();
    let output = run(&out, &["simulate"]);
    assert_cannot_write(&output, &out, "File exists (os error 17)");
    assert!(output.stdout.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_that_cannot_be_written_is_named_in_the_error() {
    let dir = scratch("csv-is-a-folder");
    std::fs::create_dir(dir.join("p2.csv")).unwrap();
    let output = run(&dir, &["simulate"]);
    assert_cannot_write(&output, &dir.join("p2.csv"), "Is a directory (os error 21)");
    // p1.csv was written before, whole; p2.csv is still the folder.
    assert!(dir.join("p2.csv").is_dir());
    std::fs::remove_dir(dir.join("p2.csv")).unwrap();
    assert_eq!(names(&dir), ["p1.csv"]);
    assert!(assert_complete(&dir).is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_full_disk_is_an_error_naming_the_file_and_leaves_no_partial_file() {
    // Files may not grow beyond 100 blocks (a few 10 kB; a CSV is 240 kB),
    // and writing further fails with EFBIG instead of killing the process:
    // a disk that fills up during the write.
    let dir = scratch("full-disk");
    let output = Command::new("sh")
        .arg("-c")
        .arg("ulimit -f 100 && trap '' XFSZ && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_gbm-vehicle"))
        .args(["simulate", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_cannot_write(&output, &dir.join("p1.csv"), "File too large (os error 27)");
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_closed_standard_output_ends_the_run_quietly() {
    // As in `gbm-vehicle | head -1`: the reader is gone before the first line.
    let dir = scratch("closed-stdout");
    let mut child = spawn(&dir, &["simulate"]);
    drop(child.stdout.take());
    let output = child.wait_with_output().unwrap();
    let message = stderr(&output);
    // The code of a process ended by SIGPIPE, without a word.
    assert_eq!(output.status.code(), Some(141), "{message}");
    assert_eq!(message, "");
    assert!(assert_complete(&dir).is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_trained_weights_load_back_bitwise() {
    let dir = scratch("weights");
    let output = run(&dir, &SHORT_RUN);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(assert_complete(&dir).is_empty());
    let setup = TrainingSetup {
        checkpoints: 3,
        threshold: 0.5,
        max_stage_iterations: 4,
        ..TrainingSetup::default()
    };
    let trained = train_paper_network(&setup, None, |_| ControlFlow::Continue(())).unwrap();
    assert_eq!(trained.training.iterations, 4);
    let json = std::fs::read_to_string(dir.join("theta-trained.json")).unwrap();
    let mut sim = simulation(
        ComponentVehicle,
        &Maneuver::P1,
        &paper_network(9).initial_weights(),
    )
    .unwrap();
    sim.load_parameters_json(&json).unwrap();
    let loaded = sim.parameters()[sim.slot_weights(SLOT).unwrap()].to_vec();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&loaded), bits(&trained.theta));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_training_is_reported_with_its_message() {
    // Adam's step 1e200 sends the weights to infinity at the first step.
    let dir = scratch("failed-training");
    let output = run(
        &dir,
        &[
            "paper",
            "--learning-rate",
            "1e200",
            "--threshold",
            "0.01",
            "--checkpoints",
            "3",
        ],
    );
    let message = stderr(&output);
    assert_eq!(output.status.code(), Some(1), "{message}");
    assert!(
        message.starts_with(
            "gbm-vehicle: training failed after 1 steps, with 3 samples per experiment in the horizon: "
        ),
        "{message}"
    );
    assert_eq!(names(&dir), ["p1.csv", "p2.csv", "p3.csv", "p4.csv"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn validate_needs_to_know_the_variant_and_reads_saved_weights() {
    let dir = scratch("validate");
    // The paper's short run writes theta-trained.json: the paper's network,
    // the architecture of variant (a).
    let output = run(&dir, &SHORT_RUN);
    assert!(output.status.success(), "{}", stderr(&output));
    let params = dir.join("theta-trained.json");
    let params = params.to_str().unwrap();
    let output = run(&dir, &["validate", "--params", params]);
    assert_eq!(output.status.code(), Some(1));
    assert_eq!(
        stderr(&output),
        format!(
            "gbm-vehicle: cannot tell the variant of {params}: its name is not weights-<variant>.json; give it with --variant (a..f)\n"
        )
    );
    let output = run(&dir, &["validate", "--params", params, "--variant", "a"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8(output.stdout).unwrap();
    assert!(text.contains("(a) the paper's grey box, p1 from"), "{text}");
    // One row per maneuver.
    for name in ["p1", "p2", "p3", "p4"] {
        assert!(
            text.lines()
                .any(|l| l.starts_with(name) && l.ends_with("rad")),
            "{text}"
        );
    }
    // The invariant variant's network does not fit these parameters.
    let output = run(&dir, &["validate", "--params", params, "--variant", "b"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stderr(&output).contains("not `ComponentInvariant`"),
        "{}",
        stderr(&output)
    );
    // Plot and report before any variant was trained say how to train one.
    let output = run(&dir, &["report"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stderr(&output).contains("no variant is trained yet in")
            && stderr(&output).contains("train one first (gbm-vehicle train --variant a"),
        "{}",
        stderr(&output)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn trained_variants_are_reported_and_plotted_from_their_saved_files() {
    let dir = scratch("variants");
    // (c) finishes in a few steps; (b) is stopped after 3 steps a stage.
    for (variant, limit) in [("c", "2000"), ("b", "3")] {
        let output = run(
            &dir,
            &[
                "train",
                "--variant",
                variant,
                "--max-stage-iterations",
                limit,
            ],
        );
        assert!(output.status.success(), "{}", stderr(&output));
    }
    let study = dir.join("study");
    for name in [
        "weights-b.json",
        "weights-c.json",
        "training-b.json",
        "training-c.json",
    ] {
        assert!(study.join(name).exists(), "{name}");
    }
    let output = run(&dir, &["report"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8(output.stdout).unwrap();
    assert!(
        text.contains("variants not trained yet in") && text.contains("(left out): a, d, e, f"),
        "{text}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study.join("report.json")).unwrap()).unwrap();
    let variants = report.as_array().unwrap();
    assert_eq!(variants.len(), 2);
    for (v, name) in variants.iter().zip(["b", "c"]) {
        assert_eq!(v["name"], name);
        assert!(v["seconds"].as_f64().unwrap() > 0.0);
        let record = &v["record"];
        assert!(record["settings"]["seed"].is_u64(), "{record}");
        assert!(
            record["stages"]
                .as_array()
                .unwrap()
                .iter()
                .all(|s| s["seconds"].is_f64())
        );
        let maneuvers = v["maneuvers"].as_array().unwrap();
        let names: Vec<&str> = maneuvers
            .iter()
            .map(|m| m["maneuver"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["p1", "p2", "p3", "p4"]);
        for m in maneuvers {
            for window in ["to_10", "from_10"] {
                // x, y and psi, each its max and RMS deviation.
                let d = m[window].as_array().unwrap();
                assert_eq!(d.len(), 3);
                for signal in d {
                    let (max, rms) = (
                        signal["max"].as_f64().unwrap(),
                        signal["rms"].as_f64().unwrap(),
                    );
                    assert!(0.0 < rms && rms <= max, "{m}");
                }
            }
            assert!(m["d_max_10"].as_f64().unwrap() > 0.0);
            // The invariant variant keeps the loads at m g.
            let load_sum = m["load_sum"].as_f64().unwrap();
            assert!(
                if name == "b" {
                    load_sum <= 1e-9 * 1450.0 * 9.81
                } else {
                    load_sum > 1.0
                },
                "{name}: {load_sum}"
            );
        }
    }
    let md = std::fs::read_to_string(study.join("report.md")).unwrap();
    assert!(
        md.contains("| (b) invariant-preserving (f_Rz learned), p1 |"),
        "{md}"
    );
    let output = run(&dir, &["plot"]);
    assert!(output.status.success(), "{}", stderr(&output));
    for name in [
        "track-b-p4.svg",
        "track-c-p1.png",
        "normal-loads-b-p2.svg",
        "summary.svg",
        "steering.png",
        "history-loss.svg",
    ] {
        assert!(study.join(name).exists(), "{name}");
    }
    assert!(assert_complete(&dir).is_empty());
    assert!(assert_complete(&study).is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}
