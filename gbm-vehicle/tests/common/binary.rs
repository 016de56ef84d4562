//! Running the experiment binary in tests, and checking that the files it
//! leaves in its out folder are complete.

use gbm_vehicle::Maneuver;
use gbm_vehicle::components::ComponentVehicle;
use gbm_vehicle::grey_box::{paper_network, simulation};
use modia_runtime::Slot;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The `gbm-vehicle` binary, to be given arguments.
pub fn gbm_vehicle() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gbm-vehicle"))
}

/// The arguments of a short run of the paper's experiment: training on 3
/// checkpoints with d_t = 0.5 m, which stops after 4 Adam steps, then the
/// validation and the figures; a few 100 ms.
pub const SHORT_RUN: [&str; 7] = [
    "paper",
    "--checkpoints",
    "3",
    "--threshold",
    "0.5",
    "--max-stage-iterations",
    "4",
];

/// Starts the binary with the out folder `out` and `args`, its standard
/// output and error piped.
pub fn spawn(out: &Path, args: &[&str]) -> Child {
    gbm_vehicle()
        .arg("--out")
        .arg(out)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A fresh, empty folder for the test `name` (removed first if a run
/// before left it).
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gbm-vehicle-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The names in `dir`, sorted.
pub fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Whether `name` is a temporary file of the atomic writes.
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.ends_with(".tmp")
}

/// Asserts that every file in `dir` (and its folders) under a final name
/// is complete: CSVs have the header and all 301 rows of 0..15 s with
/// every field, the paper's JSON weights load into the grey-box model,
/// training checkpoints are ones, other JSON files parse, Markdown ends
/// with its last line, SVGs are closed and PNGs end with their `IEND`
/// chunk. Returns the temporary files found.
pub fn assert_complete(dir: &Path) -> Vec<String> {
    let (mut temporary, fin): (Vec<String>, Vec<String>) =
        names(dir).into_iter().partition(|n| is_temporary(n));
    for name in &fin {
        let path = dir.join(name);
        if path.is_dir() {
            temporary.extend(assert_complete(&path));
            continue;
        }
        let bytes = std::fs::read(&path).unwrap();
        let what = format!("{} ({} bytes)", path.display(), bytes.len());
        match name.rsplit('.').next() {
            Some("csv") => {
                let text = String::from_utf8(bytes).unwrap();
                assert!(text.ends_with('\n'), "{what} ends mid-row");
                let fields = text.lines().next().unwrap().split(',').count();
                assert!(fields > 30, "{what}");
                assert_eq!(text.lines().count(), 302, "{what}");
                for line in text.lines().skip(1) {
                    assert_eq!(line.split(',').count(), fields, "{what}: {line}");
                    for value in line.split(',') {
                        value
                            .parse::<f64>()
                            .unwrap_or_else(|e| panic!("{what}: {value}: {e}"));
                    }
                }
            }
            Some("json")
                if name == "training-checkpoint.json" || name.starts_with("checkpoint-") =>
            {
                let state: serde_json::Value =
                    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{what}: {e}"));
                assert_eq!(state["format"], "modia-rs training checkpoint 1", "{what}");
            }
            Some("json") if !name.starts_with("theta-") => {
                serde_json::from_slice::<serde_json::Value>(&bytes)
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
            }
            Some("md") => {
                let text = String::from_utf8(bytes).unwrap();
                assert!(text.ends_with('\n'), "{what}");
            }
            Some("json") => {
                let mut sim = simulation(
                    ComponentVehicle,
                    &Maneuver::P1,
                    &paper_network(9).initial_weights(),
                )
                .unwrap();
                let text = String::from_utf8(bytes).unwrap();
                sim.load_parameters_json(&text)
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
            }
            Some("svg") => {
                let text = String::from_utf8(bytes).unwrap();
                assert!(
                    text.starts_with("<svg") && text.ends_with("</svg>\n"),
                    "{what}"
                );
            }
            Some("png") => {
                assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{what}");
                assert!(bytes.ends_with(b"IEND\xaeB`\x82"), "{what}");
            }
            _ => panic!("unexpected file {what}"),
        }
    }
    temporary
}
