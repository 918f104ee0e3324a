//! `submit`, `status`, `list`, `cancel`, `delete`: one call each.

use std::path::Path;

use super::Global;
use super::connect::connect;
use crate::client::{CreateOptions, ListFilter};
use crate::error::Result;
use crate::losses;
use crate::record::{State, StudyInfo, format_time};
use crate::study_file;

pub async fn submit(global: &Global, path: &Path, priority: i32, request_id: Option<String>) -> Result<()> {
    let (study, _plan) = study_file::load(path)?;
    let client = connect(global).await?;
    let options = CreateOptions { priority, request_id: request_id.unwrap_or_default() };
    let record = client.create(&study, &options).await?;
    // The id alone on stdout, for scripts; the work beside it for people.
    println!("{}", record.id);
    if !global.quiet {
        eprintln!("queued {}: {}", record.id, crate::record::work(&record));
    }
    Ok(())
}

pub async fn status(global: &Global, id: &str) -> Result<()> {
    let record = connect(global).await?.get(id).await?;
    print!("{}", describe(&record));
    Ok(())
}

pub async fn list(global: &Global, state: Option<State>, owner: Option<String>) -> Result<()> {
    let client = connect(global).await?;
    let studies = client.list(&ListFilter { state, owner, page_size: 0 }).await?;
    let rows: Vec<[String; 6]> = studies
        .iter()
        .map(|s| {
            [
                s.id.clone(),
                s.state.name().to_string(),
                s.owner.clone(),
                format!("{}/{}", s.steps_done, s.total_steps),
                s.create_time.map(format_time).unwrap_or_default(),
                s.study.name.clone().unwrap_or_default(),
            ]
        })
        .collect();
    let header = ["ID", "STATE", "OWNER", "STEPS", "CREATED", "NAME"].map(String::from);
    let mut widths = header.clone().map(|h| h.len());
    for row in &rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    for row in std::iter::once(&header).chain(&rows) {
        let cells: Vec<String> = row.iter().zip(widths).map(|(c, w)| format!("{c:<w$}")).collect();
        println!("{}", cells.join("  ").trim_end());
    }
    Ok(())
}

pub async fn cancel(global: &Global, id: &str) -> Result<()> {
    let record = connect(global).await?.cancel(id).await?;
    println!("{}: {}", record.id, record.state.name());
    Ok(())
}

pub async fn delete(global: &Global, id: &str) -> Result<()> {
    let client = connect(global).await?;
    client.delete(id).await?;
    println!("{}: deleted", crate::client::study_name(id).trim_start_matches(rmuq_proto::STUDY_PREFIX));
    Ok(())
}

/// The `status` report: one `key: value` line each.
fn describe(s: &StudyInfo) -> String {
    let mut lines = vec![
        ("id", s.id.clone()),
        ("name", s.study.name.clone().unwrap_or_default()),
        ("owner", s.owner.clone()),
        ("state", s.state.name().to_string()),
        ("steps", format!("{}/{}", s.steps_done, s.total_steps)),
        ("work", format!("{} sample-steps", s.sample_steps)),
        ("priority", s.priority.to_string()),
        ("attempts", s.attempts.to_string()),
    ];
    for (key, time) in [("created", s.create_time), ("started", s.start_time), ("ended", s.end_time)] {
        if let Some(t) = time {
            lines.push((key, format_time(t)));
        }
    }
    if let Some(error) = &s.error {
        lines.push(("error", error.clone()));
    }
    if let Some(summary) = &s.summary {
        for series in &summary.series {
            let final_e_x = match (series.final_e_x_mean, series.final_e_x_std) {
                (Some(m), Some(sd)) => format!("final e_x {m:.6e} ± {sd:.3e} m"),
                _ => "no sample left".into(),
            };
            lines.push((
                series.series.name(),
                format!(
                    "{final_e_x}, integral of mean e_x {}, {}",
                    losses::figure(series.e_x_mean_integral, |v| format!("{v:.6e} m s")),
                    losses::lost(series)
                ),
            ));
        }
        lines.push(("wall time", format!("{:.3} s", summary.wall_seconds)));
    }
    lines.iter().map(|(k, v)| format!("{k:>13}: {v}\n")).collect()
}
