//! Prints the exact trade-off curve of `lcmdp tradeoff` by the decomposition's basis walk
//! ([`planner::tradeoff::exact_curve`]) as CSV (`from,to,value_from,value_to,slope,gap,merged`), with its
//! counters on standard error.
//!
//! `cargo run --release -p planner --example exact_curve -- configs/paper.toml bound.length 100 220`

use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [file, key, from, to] = args.as_slice() else {
        return Err("usage: exact_curve FILE PARAMETER FROM TO".into());
    };
    let exp = planner::Experiment::load(Path::new(file))?;
    let parameter = planner::tradeoff::Parameter::parse(key)?;
    let t = std::time::Instant::now();
    let c = planner::tradeoff::exact_curve(&exp, &parameter, from.parse()?, to.parse()?, &planner::Silent)?;
    println!("from,to,value_from,value_to,slope,gap,merged");
    for p in &c.pieces {
        println!("{},{},{},{},{},{},{}", p.from, p.to, p.value_from, p.value_to, p.slope, p.gap, p.merged);
    }
    // Neighbours disagree when they do not meet: another end, or values more than 1e-9 relative apart.
    let contradictions = c
        .pieces
        .windows(2)
        .filter(|w| {
            w[0].to != w[1].from || (w[0].value_to - w[1].value_from).abs() > 1e-9 * w[1].value_from.abs().max(1.0)
        })
        .count();
    eprintln!(
        "status {}, pieces {}, breakpoints {}, merged kinks {}, reached {}, pricing solves {}, first solve's \
         iterations {}, pivots {}, columns {}, sweeps {}, largest gap {:.2e}, neighbours that disagree {}, {:.2} s \
         ({:.2} s wall with the setup)",
        c.status,
        c.pieces.len(),
        c.pieces.len().saturating_sub(1),
        c.pieces.iter().map(|p| p.merged).sum::<u32>(),
        c.reached,
        c.pricing_solves,
        c.first_iterations,
        c.pivots,
        c.columns,
        c.sweeps,
        c.pieces.iter().map(|p| p.gap).fold(0.0, f64::max),
        contradictions,
        c.seconds,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
