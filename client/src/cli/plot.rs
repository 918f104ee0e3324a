//! `rmuq plot`: one figure from an output directory or a server study, or
//! two to six of them overlaid.

use std::path::Path;

use super::{Global, PlotArgs};
use crate::error::Result;
use crate::figures::{self, Figure, Options, Source};
use crate::results::Results;

pub fn plot(global: &Global, args: &PlotArgs) -> Result<()> {
    let options = Options {
        metrics: args.metric.clone(),
        series: args.series.clone(),
        stat: args.stat,
        log: args.log,
        window: args.t,
        width: args.width,
        height: args.height,
    };
    let several = args.sources.len() > 1;
    // Whatever can be refused without the results is refused before any is fetched.
    if let Some(figure) = args.figure.or(several.then_some(Figure::Compare)) {
        options.check(figure, args.sources.len())?;
    }
    let loaded = args.sources.iter().map(|s| load(global, s)).collect::<Result<Vec<Results>>>()?;
    let studies: Vec<Source> =
        args.sources.iter().zip(&loaded).map(|(source, results)| Source { source, results }).collect();
    let figure = match args.figure {
        Some(figure) => figure,
        None if several => Figure::Compare,
        None => Figure::default_for(&loaded[0]),
    };
    let notes = figures::render(figure, &studies, &options, &args.out)?;
    if !global.quiet {
        for note in notes {
            eprintln!("note: {note}");
        }
        println!("wrote {}", args.out.display());
    }
    Ok(())
}

/// The results of one source: an output directory, else a server study's id.
fn load(global: &Global, source: &str) -> Result<Results> {
    let dir = Path::new(source);
    if dir.is_dir() { Results::from_dir(dir) } else { super::block_on(super::watch::results(global, source)) }
}
