//! `rmuq run`: a study to the end, into an output directory, in-process or on a server.

use rmuq::engine::Update;
use rmuq::{Plan, Study, Window};

use super::connect::connect_or_embed;
use super::sink::RunSink;
use super::watch::{Follower, follow};
use super::{Global, RunArgs};
use crate::client::CreateOptions;
use crate::error::{Error, Result};
use crate::local;
use crate::progress::{Mode, Progress};
use crate::study_file;

pub fn run(global: &Global, args: &RunArgs) -> Result<()> {
    let (study, plan) = study_file::load(&args.study)?;
    let mut progress = Progress::new(Mode::detect(global.quiet));
    progress.expect(&plan);
    if args.local {
        let mut sink = RunSink::create(&args.out, &plan, args.trace > 0)?;
        let summary = local::run_updates(&plan, args.threads, args.trace, &mut |update| match update {
            Update::Final(w) => {
                progress.window(&w);
                sink.window(&w)
            }
            Update::Pilot(w) => {
                progress.pilot(&w);
                Ok(())
            }
            Update::Check(check) => {
                progress.check(&check);
                Ok(())
            }
            Update::Intervals(_) | Update::Influence(_) => Ok(()),
        })?;
        return sink.finish(&summary, !args.no_figures, &progress);
    }
    if args.trace > 0 {
        return Err(Error::Invalid("--trace needs --local: per-sample paths are not part of the server API".into()));
    }
    super::block_on(remote(global, args, &study, &plan, &mut progress))
}

/// Creates the study on a server (embedded if need be) and follows it to the end.
async fn remote(global: &Global, args: &RunArgs, study: &Study, plan: &Plan, progress: &mut Progress) -> Result<()> {
    let connection = connect_or_embed(global, args.data_dir.clone(), args.threads, progress).await?;
    let client = &connection.client;
    let record = client.create(study, &CreateOptions::default()).await?;
    progress.note(&format!("study {} created on {}: {}", record.id, client.address(), crate::record::work(&record)));
    let mut sink = RunSink::create(&args.out, plan, false)?;
    let followed = tokio::select! {
        followed = follow(client, &record.id, progress, &mut sink) => followed,
        _ = tokio::signal::ctrl_c() => {
            client.cancel(&record.id).await?;
            Err(Error::Cancelled(format!("interrupted: study {} cancelled", record.id)))
        }
    };
    let finished = followed.and_then(|summary| sink.finish(&summary, !args.no_figures, progress));
    if let Some(embedded) = connection.embedded {
        embedded.stop().await;
    }
    finished
}

impl Follower for RunSink {
    fn window(&mut self, progress: &mut Progress, window: &Window) -> Result<()> {
        progress.window(window);
        RunSink::window(self, window)
    }
}
