//! The certificate decides, on PRISM case studies exported by Storm (`scripts/export_prism_cases.py`, which also
//! prints Storm's own values; stormpy is not needed here): `configs/coin2_16.toml`, where clarabel's answer at its
//! default tolerance is not certified, and `configs/firewire.toml`, a maximisation certified by an upper bound.

use std::path::Path;
use std::process::Command;

use planner::{Experiment, Method, Outcome};

fn config(name: &str) -> Experiment {
    Experiment::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)).unwrap()
}

/// Storm 2.0's multi-objective value of the coin query (`scripts/export_prism_cases.py`): min steps s.t. work1
/// <= 1000 and P(F heads) >= 0.505. Storm works to about 1e-4 by default, so the planner's certified answer must
/// agree to that, and its own certificate says the rest.
const COIN_STORM: f64 = 3134.399989142492;

/// Storm's value of the firewire query: max time s.t. time_sending <= 5 and P(F node1_root) >= 0.6.
const FIREWIRE_STORM: f64 = 239.20000079970234;

/// The LP at clarabel's default tolerance (1e-9) on the coin model: a policy whose certificate fails (it is
/// 1e-5 from the certified bound and misses the probability bound by 3e-6, beyond the tolerance 1e-6). With
/// `method = "lp"` that is the answer: uncertified, exit 5. `auto` solves it (3,080 LP variables, more than
/// [`lp_solver::AUTO_DECOMPOSITION_VARIABLES`]) by the decomposition, whose answer is certified at once and is
/// Storm's value. (The order of auto's retries after an uncertified LP is unit-tested in `planner::attempts`.)
#[test]
fn an_uncertified_lp_answer_is_never_certified_and_auto_certifies_its_own() {
    let mut exp = config("coin2_16.toml");
    exp.solver.method = Method::Lp;
    let lp = planner::plan(&exp).unwrap();
    assert_eq!(lp.outcome(), Outcome::Uncertified, "{:?}", lp.certificate);
    assert_eq!(lp.attempts.len(), 1);
    let c = lp.certificate.as_ref().unwrap();
    assert!(!c.certified && (c.worst_violation() > c.tolerance || c.gap.unwrap().abs() > c.tolerance), "{c:?}");

    exp.solver.method = Method::Auto;
    let auto = planner::plan(&exp).unwrap();
    assert_eq!(auto.outcome(), Outcome::Certified, "{:?}", auto.attempts);
    assert_eq!(auto.attempts.len(), 1, "{:?}", auto.attempts);
    assert_eq!(auto.attempts[0].method, lp_solver::Method::Decomposition);
    assert!(auto.attempts[0].kept);
    let e = auto.evaluation.as_ref().unwrap();
    let c = auto.certificate.as_ref().unwrap();
    // The exact evaluation meets the probability bound within the tolerance, and the value is Storm's.
    assert!(e.reach_probabilities[0] >= 0.505 - c.tolerance, "{}", e.reach_probabilities[0]);
    assert!((c.objective - COIN_STORM).abs() <= 1e-4 * COIN_STORM, "{} vs Storm {COIN_STORM}", c.objective);
    let r = auto.report();
    assert_eq!(r.outcome, Outcome::Certified);
    assert_eq!(r.lp.attempts.len(), auto.attempts.len());
}

/// A maximisation is certified by an upper bound from the LP's dual checked for feasibility: on firewire the
/// gap is within the tolerance and the value is Storm's.
#[test]
fn a_maximisation_is_certified_by_its_upper_bound() {
    let plan = planner::plan(&config("firewire.toml")).unwrap();
    assert_eq!(plan.outcome(), Outcome::Certified, "{:?}", plan.certificate);
    let c = plan.certificate.as_ref().unwrap();
    let ub = c.upper_bound.unwrap();
    // The policy may beat the bound by what it breaks the constraints by (the spec's probability falls 1.2e-8
    // short): within the tolerance.
    assert!(ub >= c.objective - c.evaluation_error - c.tolerance * c.objective, "{c:?}");
    assert!(c.gap.unwrap().abs() <= c.tolerance, "{c:?}");
    assert!((c.objective - FIREWIRE_STORM).abs() <= 1e-6 * FIREWIRE_STORM, "{} vs Storm {FIREWIRE_STORM}", c.objective);
}

/// The command line's exit status follows the outcome: 5 for the uncertified LP answer, 0 for auto's.
#[test]
fn an_uncertified_answer_exits_5() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/coin2_16.toml");
    let out = std::env::temp_dir().join(format!("lcmdp-trust-{}", std::process::id()));
    let run = |method: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
            .arg("run")
            .arg(&file)
            .args(["--method", method, "--out"])
            .arg(out.join(method))
            .output()
            .unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned())
    };
    let (code, text) = run("lp");
    assert_eq!(code, Some(5), "{text}");
    assert!(text.contains("NOT CERTIFIED (exit 5)"), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("lp/report.json")).unwrap()).unwrap();
    assert_eq!(report["outcome"], "uncertified");
    let (code, text) = run("auto");
    assert_eq!(code, Some(0), "{text}");
    assert!(!text.contains("NOT CERTIFIED"), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("auto/report.json")).unwrap()).unwrap();
    assert_eq!(report["outcome"], "certified");
    let _ = std::fs::remove_dir_all(&out);
}

/// Specs over the names PRISM models use: on firewire (Storm's export, label `node1_root`), the regex form over
/// the braced or quoted name, `.*{node1_root}.*`, is the LTL spec `F node1_root` (the same language of label
/// words: some state carries the label), so the DFA, the product and the answer are the LTL run's.
#[test]
fn a_spec_over_a_multi_character_label_plans_as_its_ltl_form() {
    let ltl = planner::plan(&config("firewire.toml")).unwrap();
    let (l, lr) = (ltl.certificate.as_ref().unwrap(), ltl.report());
    for text in [".*{node1_root}.*", r#".*"node1_root".*"#, "(?:.*{node1_root})+.*"] {
        let mut exp = config("firewire.toml");
        exp.specs[0].form = planner::SpecForm::Regex(text.into());
        let plan = planner::plan(&exp).unwrap();
        assert_eq!(plan.outcome(), Outcome::Certified, "{text}");
        let c = plan.certificate.as_ref().unwrap();
        assert!((c.objective - l.objective).abs() <= 1e-12 * l.objective, "{text}: {} vs {}", c.objective, l.objective);
        let r = plan.report();
        let (a, b) = (&r.automata["node1_root"], &lr.automata["node1_root"]);
        assert_eq!((a.states, a.accepting), (b.states, b.accepting), "{text}");
        assert_eq!(r.product.states_built, lr.product.states_built, "{text}");
        let (p, q) = (&plan.evaluation.as_ref().unwrap(), &ltl.evaluation.as_ref().unwrap());
        assert!((p.reach_probabilities[0] - q.reach_probabilities[0]).abs() <= 1e-12, "{text}");
    }
}
