//! Hardening of the `.asc` reader: only regular files, bounded sizes, no allocation from untrusted headers,
//! and no panic on random or mutated input.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use terrain::Grid;

/// A bound that only a hang or an exponential blowup exceeds (the machines are shared and slow in debug
/// builds: these checks are not speed measurements, which live in benches/).
const HANG: Duration = Duration::from_secs(20);

fn read_err(path: &Path) -> String {
    Grid::read_asc(path).unwrap_err().to_string()
}

fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("terrain-asc-hardening-{}-{name}", std::process::id()))
}

#[test]
fn non_regular_files_are_refused_before_reading() {
    if Path::new("/dev/zero").exists() {
        let start = Instant::now();
        let e = read_err(Path::new("/dev/zero"));
        assert_eq!(e, "/dev/zero: is a character device, expected a regular file");
        assert!(start.elapsed() < HANG);
    }
    let dir = temp_path("dir");
    std::fs::create_dir_all(&dir).unwrap();
    assert_eq!(read_err(&dir), format!("{}: is a directory, expected a regular file", dir.display()));
    let _ = std::fs::remove_dir(&dir);
    // A fifo would block a plain read forever; it is refused from its metadata, before it is opened.
    let fifo = temp_path("fifo");
    if std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
        assert_eq!(read_err(&fifo), format!("{}: is a fifo, expected a regular file", fifo.display()));
        let _ = std::fs::remove_file(&fifo);
    }
    assert_eq!(Grid::MAX_ASC_BYTES, 2 << 30);
}

#[test]
fn huge_headers_fail_before_allocating() {
    let head = |ncols: &str, nrows: &str| {
        format!("ncols {ncols}\nnrows {nrows}\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5 6\n")
    };
    let start = Instant::now();
    let e = Grid::parse_asc(&head("100000", "100000"), "big.asc").unwrap_err().to_string();
    assert_eq!(e, "big.asc:2: ncols x nrows = 100000 x 100000 = 10000000000 cells is more than the limit of 25000000");
    let e = Grid::parse_asc(&head("4000000000", "4000000000"), "big.asc").unwrap_err().to_string();
    assert!(e.starts_with("big.asc:2: ncols x nrows = 4000000000 x 4000000000 = 16000000000000000000 cells"), "{e}");
    // The product would overflow 64 bits: still the same clear error.
    let e = Grid::parse_asc(&head("18446744073709551615", "3"), "big.asc").unwrap_err().to_string();
    assert!(e.contains("cells is more than the limit of 25000000"), "{e}");
    // Within the cell limit, but far more cells than the file can hold: refused before the allocation.
    let e = Grid::parse_asc(&head("5000", "5000"), "big.asc").unwrap_err().to_string();
    assert_eq!(
        e,
        "big.asc:2: the header declares 25000000 cells (5000 rows x 5000 columns) but the file has only 6 values"
    );
    // The header line named is that of the later of ncols / nrows.
    let text = "nrows 9000\nxllcorner 0\nncols 9000\nyllcorner 0\ncellsize 1\n1\n";
    assert!(Grid::parse_asc(text, "m").unwrap_err().to_string().starts_with("m:3: ncols x nrows = 9000 x 9000"));
    assert!(start.elapsed() < HANG);
    assert_eq!(Grid::MAX_ASC_CELLS, 25_000_000);
    // A small file that fits is unaffected.
    let g = Grid::parse_asc(&head("3", "2"), "ok.asc").unwrap();
    assert_eq!((g.nrows(), g.ncols()), (2, 3));
    // And the reader reads regular files as before.
    let path = temp_path("ok.asc");
    std::fs::write(&path, head("3", "2")).unwrap();
    assert_eq!(Grid::read_asc(&path).unwrap(), g);
    std::fs::write(&path, b"ncols 1\nnrows 1\n\xff\n").unwrap();
    assert_eq!(read_err(&path), format!("{}: the file is not valid UTF-8", path.display()));
    let _ = std::fs::remove_file(&path);
}

const SEED: &str = "NCOLS 3\nnrows 2\nxllcenter 10.5\nYLLCORNER 20\ncellsize 1\nnodata_value -1\n1 2 -1\n4\n5 6\n";

fn mutated() -> impl Strategy<Value = String> {
    let chars: Vec<char> = "0123456789 \n.-+eE9xnrowsclNODATA_value".chars().collect();
    prop::collection::vec((any::<prop::sample::Index>(), 0u8..3, prop::sample::select(chars)), 0..12).prop_map(
        |edits| {
            let mut s: Vec<char> = SEED.chars().collect();
            for (at, kind, c) in edits {
                let i = at.index(s.len() + 1);
                match kind {
                    0 if i < s.len() => {
                        s.remove(i);
                    }
                    1 if i < s.len() => s[i] = c,
                    _ => s.insert(i, c),
                }
            }
            s.into_iter().collect()
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 21), ..ProptestConfig::default() })]

    /// Random bytes and mutated valid files: the parser returns (Ok or Err), quickly, and a grid it returns
    /// keeps its invariants.
    #[test]
    fn parse_asc_never_panics(text in prop_oneof![
        mutated(),
        prop::collection::vec(any::<u8>(), 0..2048).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]) {
        let start = Instant::now();
        if let Ok(g) = Grid::parse_asc(&text, "fuzz.asc") {
            prop_assert_eq!(g.values().len(), g.nrows() * g.ncols());
            prop_assert!(g.nrows() * g.ncols() <= Grid::MAX_ASC_CELLS);
        }
        prop_assert!(start.elapsed() < HANG);
    }
}
