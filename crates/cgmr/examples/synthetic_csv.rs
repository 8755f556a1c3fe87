//! Writes made-up demonstrations as CSV to standard output, to try the `cgmr` command line
//! without data of your own: three curved approaches, 3 s at 50 Hz, to (30, -20) in 2-D or
//! (5, 5, 10) in 3-D.
//!
//! `cargo run -p cgmr --example synthetic_csv -- 2 > demos.csv` (or `-- 3`)

use cgmr::data::synthetic::SyntheticConfig;
use cgmr::prelude::*;

fn main() -> Result<(), cgmr::Error> {
    let target = match std::env::args().nth(1).as_deref() {
        None | Some("2") => vec![30.0, -20.0],
        Some("3") => vec![5.0, 5.0, 10.0],
        Some(other) => {
            eprintln!("usage: synthetic_csv [2|3] (got `{other}`)");
            std::process::exit(2);
        }
    };
    let demos = SyntheticConfig::builder()
        .dim(target.len())
        .target(target)
        .scale(40.0)
        .samples(150)
        .dt(0.02)
        .build()?
        .generate()?;
    write_csv(&demos, std::io::stdout().lock())?;
    Ok(())
}
