//! `rmuq evaluate`: a batch of designs over one base study, in-process or on
//! a server, printed as one line of figures per design and series.
//!
//! The designs file is CSV because that is what a spreadsheet or a design of
//! experiments tool writes: the header names dotted study fields, each row
//! is a design, each cell a value written as JSON (`20`, `"quintic"`, or a
//! quoted list `"[20, 20, 20, 20]"` for a vector field), an empty cell
//! leaves that field as the base study has it. A whole vector per cell,
//! rather than a column per element, keeps one override per field: the
//! core's rule (src/design.rs) sets whole fields, so a half-given vector
//! could not be expressed.
//!
//! The objective column is the core's [`rmuq::design::Objective`]: a metric
//! (`--metric`, any the study reports), a statistic of it (`--statistic`),
//! integrated over t or taken at the last step (`--final`), plus `--weight`
//! times its std taken alike. A metric the study does not report is refused
//! before anything runs, with the metrics it does report.
//!
//! A design that fails (the engine's error) or whose series lose samples is
//! a row like the others, with an `inf` objective, and the rest of the batch
//! runs to its end: an optimiser learns that this design is bad, not that
//! the batch is lost. Failures, which are bugs, still end the command with
//! an error once everything is printed; lost samples, a property of the
//! design, do not.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use rmuq::Statistic;
use rmuq::design::{Objective, Over};
use rmuq::{Design, Limits, Plan, RunSummary, Series};

use super::connect::connect_or_embed;
use super::{EvaluateArgs, Global};
use crate::error::{Error, Result};
use crate::losses;
use crate::progress::{Mode, Progress};
use crate::study_file;

/// One design's run: its summary, or why it failed.
type Outcome = std::result::Result<RunSummary, String>;

pub fn evaluate(global: &Global, args: &EvaluateArgs) -> Result<()> {
    let (study, _) = study_file::load(&args.study)?;
    let designs = read_designs(&args.designs)?;
    let origin = args.designs.display().to_string();
    let progress = Progress::new(Mode::detect(global.quiet));
    // A server applies its own limits; the plans here name each design's
    // series, for the rows of a design that fails.
    let limits = if args.local { Limits::default() } else { Limits::UNLIMITED };
    let plans = rmuq::design::prepare(&study, &designs, &limits).map_err(|e| Error::invalid_study(&origin, &e))?;
    let objective = objective(args, &plans)?;
    let outcomes: Vec<Outcome> = if args.local {
        let pool = rmuq::thread_pool(args.threads);
        let batch = rmuq::evaluate(&plans, &pool, &AtomicBool::new(false), false).map_err(crate::local::run_error)?;
        batch.into_iter().map(|o| o.map(|e| e.summary).map_err(|e| e.to_string())).collect()
    } else {
        super::block_on(async {
            let connection = connect_or_embed(global, args.data_dir.clone(), args.threads, &progress).await?;
            let results = connection.client.evaluate(&study, &designs, false).await;
            if let Some(embedded) = connection.embedded {
                embedded.stop().await;
            }
            Ok::<_, Error>(results?.into_iter().map(|r| r.map(|r| r.summary).map_err(|e| e.to_string())).collect())
        })?
    };
    let table = figures_csv(&plans, &outcomes, &objective);
    print!("{table}");
    // An `inf` in the table says why on stderr, even with --quiet: a loss is
    // a result, and the table's lost and first_lost_step columns do not say
    // what it means.
    for (k, outcome) in outcomes.iter().enumerate() {
        for line in outcome.as_ref().map(losses::infinite).unwrap_or_default() {
            eprintln!("design {k}: {line}");
        }
    }
    if let Some(dir) = &args.out {
        write_out(dir, &table, &outcomes)?;
        progress.note(&format!("wrote {}: evaluation.csv, design-K/summary.json", dir.display()));
    }
    failures(&outcomes)
}

/// The objective the flags name (its series set per row), checked against
/// every design's study before anything runs.
fn objective(args: &EvaluateArgs, plans: &[Plan]) -> Result<Objective> {
    let objective = Objective {
        metric: args.metric.clone(),
        statistic: Statistic::from_name(&args.statistic).expect("clap admits only the statistics' names"),
        over: if args.at_final { Over::Final } else { Over::Integral },
        weight: args.weight,
        ..Objective::default()
    };
    for (k, plan) in plans.iter().enumerate() {
        objective.check(plan).map_err(|e| {
            let flag = e.field.strip_prefix("objective.").unwrap_or(&e.field);
            Error::Invalid(format!("--{flag}: design {k}: {}", e.message))
        })?;
    }
    Ok(objective)
}

/// The columns of the table, in order; `{second}` is the mechanism's
/// second error metric, `e_phi` for the built-ins and `e_q` for a URDF robot.
fn header(second: &str) -> String {
    format!(
        "design,series,e_x_mean_integral,e_x_std_integral,final_e_x_mean,final_e_x_std,\
         final_{second}_mean,final_{second}_std,lost,first_lost_step,objective,error"
    )
}

/// The second error metric of the table: `e_q` where the designs report it
/// and no `e_phi`, else `e_phi` (so the built-ins' table keeps its columns).
fn second_metric(plans: &[Plan]) -> &'static str {
    let reports = |name: &str| plans.first().is_some_and(|p| p.metrics.iter().any(|m| m == name));
    if reports(rmuq::stats::E_Q) && !reports(rmuq::stats::E_PHI) { rmuq::stats::E_Q } else { rmuq::stats::E_PHI }
}

/// One row per design and series: the figures an objective is made of,
/// the objective, and a failed design's error (its figures empty).
fn figures_csv(plans: &[Plan], outcomes: &[Outcome], objective: &Objective) -> String {
    let second = second_metric(plans);
    let mut out = format!("{}\n", header(second));
    let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    for (k, (plan, outcome)) in plans.iter().zip(outcomes).enumerate() {
        let objective = |series| Objective { series, ..objective.clone() }.of(outcome.as_ref().ok());
        match outcome {
            Ok(summary) => {
                for s in &summary.series {
                    let (mean, std) = match second {
                        rmuq::stats::E_Q => (s.final_e_q_mean, s.final_e_q_std),
                        _ => (s.final_e_phi_mean, s.final_e_phi_std),
                    };
                    out.push_str(&format!(
                        "{k},{},{},{},{},{},{},{},{},{},{},\n",
                        s.series.name(),
                        opt(s.e_x_mean_integral),
                        opt(s.e_x_std_integral),
                        opt(s.final_e_x_mean),
                        opt(s.final_e_x_std),
                        opt(mean),
                        opt(std),
                        s.lost,
                        s.first_lost_step.map(|step| step.to_string()).unwrap_or_default(),
                        objective(s.series),
                    ));
                }
            }
            Err(error) => {
                for series in std::iter::once(Series::Nominal).chain(plan.model.uncertain_series()) {
                    out.push_str(&format!("{k},{},,,,,,,,,{},{}\n", series.name(), objective(series), cell(error)));
                }
            }
        }
    }
    out
}

/// `text` as one CSV cell: quoted when it holds a comma, a quote or a line break.
fn cell(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) { format!("\"{}\"", text.replace('"', "\"\"")) } else { text.to_string() }
}

/// The command's end: an error naming the designs that failed (their rows
/// are printed and written like the others').
fn failures(outcomes: &[Outcome]) -> Result<()> {
    let failed: Vec<(usize, &String)> =
        outcomes.iter().enumerate().filter_map(|(k, o)| o.as_ref().err().map(|e| (k, e))).collect();
    let Some((first, why)) = failed.first() else { return Ok(()) };
    let which: Vec<String> = failed.iter().map(|(k, _)| k.to_string()).collect();
    Err(Error::Failure(format!(
        "{} of {} designs failed ({}; their rows say why); design {first}: {why}",
        failed.len(),
        outcomes.len(),
        which.join(", ")
    )))
}

fn write_out(dir: &Path, table: &str, outcomes: &[Outcome]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create", e))?;
    let file = dir.join("evaluation.csv");
    std::fs::write(&file, table).map_err(|e| Error::io(&file, "write", e))?;
    for (k, outcome) in outcomes.iter().enumerate() {
        let sub = dir.join(format!("design-{k}"));
        let file = sub.join("summary.json");
        match outcome {
            Ok(summary) => {
                std::fs::create_dir_all(&sub).map_err(|e| Error::io(&sub, "create", e))?;
                std::fs::write(&file, rmuq::report::summary_json(summary)).map_err(|e| Error::io(&file, "write", e))?;
            }
            // A summary from an earlier batch in the same directory would be taken for this design's.
            Err(_) if file.exists() => std::fs::remove_file(&file).map_err(|e| Error::io(&file, "remove", e))?,
            Err(_) => {}
        }
    }
    Ok(())
}

/// The designs of a CSV file (see the module's doc).
pub fn read_designs(path: &Path) -> Result<Vec<Design>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "read", e))?;
    parse_designs(&path.display().to_string(), &text)
}

pub fn parse_designs(origin: &str, text: &str) -> Result<Vec<Design>> {
    let mut rows = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = rows.next() else {
        return Err(Error::Invalid(format!("{origin}: empty; the first line names the fields (task.kp,task.kd)")));
    };
    let fields = cells(header).map_err(|e| Error::Invalid(format!("{origin}:1: {e}")))?;
    if let Some(bad) = fields.iter().find(|f| f.trim().is_empty()) {
        return Err(Error::Invalid(format!("{origin}:1: a column has no field name ({bad:?})")));
    }
    let mut designs = Vec::new();
    for (line, row) in rows {
        let at = |e: String| Error::Invalid(format!("{origin}:{}: {e}", line + 1));
        let values = cells(row).map_err(at)?;
        if values.len() != fields.len() {
            return Err(at(format!("{} cells for {} fields", values.len(), fields.len())));
        }
        let pairs = fields.iter().zip(values).filter(|(_, v)| !v.trim().is_empty());
        designs.push(pairs.map(|(f, v)| (f.trim().to_string(), v.trim().to_string())).collect());
    }
    if designs.is_empty() {
        return Err(Error::Invalid(format!("{origin}: no designs (one row per design after the header)")));
    }
    rmuq::design::parse(designs).map_err(|e| Error::invalid_study(origin, &e))
}

/// The cells of one CSV line: commas separate, double quotes enclose a cell
/// that holds commas, and `""` inside quotes is one quote.
fn cells(line: &str) -> Result<Vec<String>, String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        let cell = out.last_mut().expect("one cell at least");
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                cell.push('"');
            }
            ('"', true) => quoted = false,
            ('"', false) if cell.trim().is_empty() => quoted = true,
            (',', false) => out.push(String::new()),
            (c, _) => cell.push(c),
        }
    }
    if quoted { Err("a quoted cell is not closed".into()) } else { Ok(out) }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    #[test]
    fn a_csv_row_is_a_design_of_json_cells() {
        let text = "task.kp,task.kd,task.trajectory\n\"[20, 20, 20, 20]\",4,\n10,,\"\"\"step\"\"\"\n";
        let designs = parse_designs("d.csv", text).unwrap();
        assert_eq!(
            designs,
            [
                Design::new([("task.kp", json!([20, 20, 20, 20])), ("task.kd", json!(4))]),
                Design::new([("task.kp", json!(10)), ("task.trajectory", json!("step"))]),
            ]
        );
    }

    #[test]
    fn a_bad_cell_names_the_design_and_the_field() {
        let e = parse_designs("d.csv", "task.kp\n20\n\"[1, x]\"\n").unwrap_err().to_string();
        assert!(e.contains("designs[1].task.kp"), "{e}");
        let e = parse_designs("d.csv", "task.kp,task.kd\n20\n").unwrap_err().to_string();
        assert!(e.contains("d.csv:2") && e.contains("1 cells for 2 fields"), "{e}");
        assert!(parse_designs("d.csv", "task.kp\n").is_err(), "no designs");
        assert!(parse_designs("d.csv", "task.kp\n\"[1, 2\n").is_err(), "unclosed quote");
    }
}
