//! DEV-ONLY helper for `scripts/check_drn_with_storm.py` (ignored by default; needs no Storm itself).
//!
//! With `LCMDP_DRN_DIR=<dir>`, `cargo test -p lcmdp --test tests drn_storm_dump -- --ignored` writes random models
//! as `ours_<i>.drn` with a plain-text `ours_<i>.summary` of what they contain, and reads every `storm_*.drn`
//! in the directory (files exported by Storm) into `storm_*.summary`. The script compares the summaries with
//! what stormpy reads from the same files.

use crate::common;

use std::fmt::Write as _;
use std::path::Path;

use lcmdp::drn::{DrnOptions, read_drn, to_drn_string};
use lcmdp::{ChoiceId, CostId, Lcmdp, StateId};

/// One line per fact, floats in shortest round-trip form, labels sorted.
fn summary(m: &Lcmdp) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "states {}", m.num_states());
    let _ = writeln!(out, "costs {}", m.cost_names().join(" "));
    let mut init: Vec<u32> = m.initial().iter().map(|&(s, _)| s.as_u32()).collect();
    init.sort_unstable();
    let _ = writeln!(out, "initial {}", init.iter().map(u32::to_string).collect::<Vec<_>>().join(" "));
    for s in 0..m.num_states() {
        let sid = StateId::new(s);
        let mut labels: Vec<&str> = m.labels().state_props(sid).collect();
        labels.sort_unstable();
        let _ = writeln!(out, "labels {s} {}", labels.join("|"));
        for c in m.choice_range(sid) {
            let c = ChoiceId::new(c);
            let costs: Vec<String> = (0..m.cost_names().len()).map(|k| m.cost(c, CostId::new(k)).to_string()).collect();
            let (ts, ps) = m.successors(c);
            let succ: Vec<String> = ts.iter().zip(ps).map(|(t, p)| format!("{t}:{p}")).collect();
            let _ = writeln!(out, "choice {s} {} [{}] {}", m.action_name(c), costs.join(","), succ.join(" "));
        }
    }
    out
}

#[test]
#[ignore = "dev-only: used by scripts/check_drn_with_storm.py"]
fn dump_for_storm() {
    let Ok(dir) = std::env::var("LCMDP_DRN_DIR") else {
        eprintln!("LCMDP_DRN_DIR not set: nothing to do");
        return;
    };
    let dir = Path::new(&dir);
    std::fs::create_dir_all(dir).unwrap();
    for i in 0..40 {
        let model = common::model(7_000 + i);
        std::fs::write(dir.join(format!("ours_{i}.drn")), to_drn_string(&model)).unwrap();
        // What the file says: the model as read back (labels as written, see `write_drn`).
        let back = read_drn(&dir.join(format!("ours_{i}.drn")), &DrnOptions::default()).unwrap();
        std::fs::write(dir.join(format!("ours_{i}.summary")), summary(&back)).unwrap();
    }
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("storm_") && name.ends_with(".drn") {
            let text = match read_drn(&path, &DrnOptions::default()) {
                Ok(m) => summary(&m),
                Err(e) => format!("error {e}\n"),
            };
            std::fs::write(path.with_extension("summary"), text).unwrap();
        }
    }
}
