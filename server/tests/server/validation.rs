//! Every validation rule reaches a client as INVALID_ARGUMENT with a
//! BadRequest field violation naming the field (the rules themselves live in
//! `rmuq::plan`; this checks that the server passes each one through).

use rmuq_proto::error::{self, reason};
use rmuq_proto::v1;
use tonic::Code;

use crate::support::*;

/// (study file, a field the refusal must name).
const CASES: &[(&str, &str)] = &[
    ("samples = 0", "samples"),
    ("samples = 1001", "samples"),
    ("window_steps = 0", "window_steps"),
    ("[mechanism]\nkind = \"scara\"", "mechanism.kind"),
    ("[mechanism.parameters]\nzz = 1", "mechanism.parameters.zz"),
    ("[mechanism.parameters]\nl1 = [0.5, 0.5]", "mechanism.parameters.l1"),
    ("[mechanism.parameters]\nl1 = nan", "mechanism.parameters.l1"),
    ("[mechanism.parameters]\nl2 = -0.6", "mechanism.parameters.l2"),
    ("[mechanism.parameters]\nelbow = [1, 1, 0]", "mechanism.parameters.elbow[2]"),
    ("[mechanism]\nkind = \"arm2r\"\n[mechanism.parameters]\nm = [1, 0]", "mechanism.parameters.m[1]"),
    ("[uncertainty]\nmodel = \"monte_carlo\"", "uncertainty.model"),
    ("[task]\nz0 = [0.3, 0.3]", "task.z0"),
    ("[task]\nz0 = [5.0, 5.0, 0.0, 0.05]", "task.z0"),
    ("[task]\nz_end = [0.3, -4.0, 0.0, 0.05]", "task.z_end"),
    ("[task]\nz0 = [inf, 0.3, 0.0, 0.05]", "task.z0[0]"),
    ("[task]\ndt = 0", "task.dt"),
    ("[task]\ndt = nan", "task.dt"),
    ("[task]\nt_end = 0.001", "task.t_end"),
    ("[task]\nt_end = 100.0", "task.t_end"),
    ("[task]\nt_end = inf", "task.t_end"),
    ("[task]\ntrajectory = \"cubic\"", "task.trajectory"),
    ("[task]\nduration = 0", "task.duration"),
    ("[task]\nduration = -inf", "task.duration"),
    ("[task]\nkp = -1", "task.kp"),
    ("[task]\nkp = [15, 15, 15, nan]", "task.kp[3]"),
    ("[task]\nkd = [5, 5]", "task.kd"),
    ("[uncertainty.parametric]\nresample = \"daily\"", "uncertainty.parametric.resample"),
    ("[uncertainty.parametric]\nmax_redraws = 2000000", "uncertainty.parametric.max_redraws"),
    ("[uncertainty.parametric.std]\nzz = 0.1", "uncertainty.parametric.std.zz"),
    ("[uncertainty.parametric.std]\nl1 = -0.01", "uncertainty.parametric.std.l1"),
    ("[uncertainty.parametric.std]\nm_p = [0.1, 0.1]", "uncertainty.parametric.std.m_p"),
    ("[uncertainty.random_matrix]\nensemble = \"goe\"", "uncertainty.random_matrix.ensemble"),
    ("[uncertainty.random_matrix]\nsigma_m = 1.0", "uncertainty.random_matrix.sigma_m"),
    ("[uncertainty.random_matrix]\nsigma_c = -0.1", "uncertainty.random_matrix.sigma_c"),
    ("[uncertainty.random_matrix]\nsigma_e = nan", "uncertainty.random_matrix.sigma_e"),
    ("[uncertainty.random_matrix]\nensemble = \"mean_matched\"\nsigma_m = 1.3", "uncertainty.random_matrix.sigma_m"),
    ("[uncertainty.random_matrix]\nsigma_e = []", "uncertainty.random_matrix.sigma_e"),
    ("[uncertainty.random_matrix]\nsigma_e = [[1.0, 0.1], [0.5, 0.2]]", "uncertainty.random_matrix.sigma_e[1]"),
    ("[uncertainty.random_matrix]\nsigma_e = [[0.0, 2.0]]", "uncertainty.random_matrix.sigma_e[0]"),
    ("[uncertainty.random_matrix]\nsigma_e = [[nan, 0.1]]", "uncertainty.random_matrix.sigma_e[0]"),
    ("[uncertainty.calibration]\nsamples = 1", "uncertainty.calibration.samples"),
    ("[uncertainty.calibration]\nsamples = 5000", "uncertainty.calibration.samples"),
    ("[uncertainty.calibration]\nsigma_max = 1.5", "uncertainty.calibration.sigma_max"),
    ("[uncertainty.calibration]\nsigma_max = 0", "uncertainty.calibration.sigma_max"),
    ("[uncertainty.calibration]\nsigma_max = nan", "uncertainty.calibration.sigma_max"),
];

async fn refused_fields(client: &mut Client, study: v1::Study) -> Vec<String> {
    let request = v1::CreateStudyRequest { study: Some(study), ..Default::default() };
    let status = client.create_study(request).await.expect_err("the study is refused");
    assert_eq!(status.code(), Code::InvalidArgument, "{}", status.message());
    assert_eq!(error::reason_of(&status).as_deref(), Some(reason::INVALID_STUDY));
    let fields = error::field_errors(&status);
    assert!(fields.iter().all(|f| !f.message.is_empty()));
    fields.into_iter().map(|f| f.field).collect()
}

#[tokio::test]
async fn every_rule_names_its_field() {
    // Server limits are part of the rules: 1000 samples, 2000 steps here.
    let server = TestServer::start(|c| {
        c.limits.max_samples = 1000;
        c.limits.max_steps = 2000;
    })
    .await;
    let mut client = server.client().await;
    for (toml, field) in CASES {
        let fields = refused_fields(&mut client, study(toml)).await;
        assert!(fields.iter().any(|f| f == field), "{toml:?}: expected {field}, got {fields:?}");
    }
    let listed = client.list_studies(v1::ListStudiesRequest::default()).await.unwrap().into_inner();
    assert!(listed.studies.is_empty(), "nothing invalid was stored");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn all_refusals_come_together_and_message_level_gaps_are_named() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let fields = refused_fields(&mut client, study("samples = 0\n[task]\ndt = -1\nkd = [1]")).await;
    for field in ["samples", "task.dt", "task.kd"] {
        assert!(fields.iter().any(|f| f == field), "{field} in {fields:?}");
    }
    // An override whose value is unset on the wire is refused by its name, not dropped.
    let unset = v1::Study {
        mechanism: Some(v1::Mechanism {
            kind: None,
            parameters: [("l1".to_string(), v1::Numbers { value: None })].into(),
            ..Default::default()
        }),
        ..Default::default()
    };
    assert_eq!(refused_fields(&mut client, unset).await, vec!["mechanism.parameters.l1"]);
    server.handle.shutdown().await;
}
