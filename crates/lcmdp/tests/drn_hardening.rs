//! Hardening of the DRN reader: only regular files, a bounded size, no allocation from the header's counts,
//! and no panic on random or mutated input.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use lcmdp::drn::{DrnOptions, MAX_DRN_BYTES, parse_drn, read_drn};
use proptest::prelude::*;

/// A bound that only a hang or an exponential blowup exceeds (the machines are shared and slow in debug
/// builds: these checks are not speed measurements, which live in benches/).
const HANG: Duration = Duration::from_secs(20);

const GOOD: &str = "@type: MDP\n@parameters\n\n@reward_models\nrisk\n@nr_states\n2\n@nr_choices\n3\n@model\n\
                    state 0 init A\n\taction go [0.5]\n\t\t0 : 1/4\n\t\t1 : 3/4\n\
                    \taction safe [0]\n\t\t1 : 1\n\
                    state 1 goal\n\taction 0 [0]\n\t\t1 : 1\n";

fn read_err(path: &Path) -> String {
    read_drn(path, &DrnOptions::default()).unwrap_err().to_string()
}

fn parse_err(text: &str) -> String {
    parse_drn(text, "m.drn", &DrnOptions::default()).unwrap_err().to_string()
}

fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("lcmdp-drn-hardening-{}-{name}", std::process::id()))
}

#[test]
fn non_regular_files_are_refused_before_reading() {
    if Path::new("/dev/zero").exists() {
        let start = Instant::now();
        assert_eq!(read_err(Path::new("/dev/zero")), "/dev/zero: is a character device, expected a regular file");
        assert!(start.elapsed() < HANG);
    }
    let dir = temp_path("dir");
    std::fs::create_dir_all(&dir).unwrap();
    assert_eq!(read_err(&dir), format!("{}: is a directory, expected a regular file", dir.display()));
    let _ = std::fs::remove_dir(&dir);
    let fifo = temp_path("fifo");
    if std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
        assert_eq!(read_err(&fifo), format!("{}: is a fifo, expected a regular file", fifo.display()));
        let _ = std::fs::remove_file(&fifo);
    }
    assert_eq!(MAX_DRN_BYTES, 4 << 30);
    // A regular file still reads.
    let path = temp_path("ok.drn");
    std::fs::write(&path, GOOD).unwrap();
    assert_eq!(read_drn(&path, &DrnOptions::default()).unwrap().num_states(), 2);
    let _ = std::fs::remove_file(&path);
}

#[test]
fn huge_declared_counts_do_not_allocate() {
    let start = Instant::now();
    let e = parse_err(&GOOD.replace("@nr_states\n2\n", "@nr_states\n4000000000\n"));
    assert_eq!(e, "m.drn:7: @nr_states declares 4000000000 states but the file has 2");
    let e = parse_err(&GOOD.replace("@nr_choices\n3\n", "@nr_choices\n18446744073709551615\n"));
    assert_eq!(e, "m.drn:9: @nr_choices declares 18446744073709551615 choices but the file has 3");
    let e = parse_err(&GOOD.replace("@nr_states\n2\n", "@nr_states\n99999999999999\n"));
    assert_eq!(e, "m.drn:7: 99999999999999 states do not fit in u32 state ids");
    assert!(start.elapsed() < HANG, "{:?}", start.elapsed());
}

fn mutated() -> impl Strategy<Value = String> {
    let chars: Vec<char> = "0123456789 \n\t:/[],.-e@$\"statecionrgl_".chars().collect();
    let words =
        prop::sample::select(&["state ", "action ", "@model\n", "@nr_states\n", "goal", "init", "$p", "//"][..]);
    (prop::collection::vec((any::<prop::sample::Index>(), 0u8..4, prop::sample::select(chars)), 0..12), words).prop_map(
        |(edits, word)| {
            let mut s: Vec<char> = GOOD.chars().collect();
            for (at, kind, c) in edits {
                let i = at.index(s.len() + 1);
                match kind {
                    0 if i < s.len() => {
                        s.remove(i);
                    }
                    1 if i < s.len() => s[i] = c,
                    2 => s.splice(i..i, word.chars()).for_each(drop),
                    _ => s.insert(i, c),
                }
            }
            s.into_iter().collect()
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 13), ..ProptestConfig::default() })]

    /// Random bytes and mutated valid files: the parser returns (Ok or Err) without panicking, quickly.
    #[test]
    fn parse_drn_never_panics(text in prop_oneof![
        mutated(),
        prop::collection::vec(any::<u8>(), 0..2048).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]) {
        let start = Instant::now();
        let _ = parse_drn(&text, "fuzz.drn", &DrnOptions::default());
        prop_assert!(start.elapsed() < HANG);
    }
}
