//! `rmuq plot`: one figure from an output directory or a server study.

use std::path::Path;

use super::{Global, PlotArgs};
use crate::error::Result;
use crate::figures::{self, Figure};
use crate::results::Results;

pub fn plot(global: &Global, args: &PlotArgs) -> Result<()> {
    let dir = Path::new(&args.source);
    let results = if dir.is_dir() {
        Results::from_dir(dir)?
    } else {
        super::block_on(super::watch::results(global, &args.source))?
    };
    let figure = args.figure.unwrap_or_else(|| Figure::default_for(&results));
    figures::render(&results, figure, &args.out, (args.width, args.height))?;
    if !global.quiet {
        println!("wrote {}", args.out.display());
    }
    Ok(())
}
