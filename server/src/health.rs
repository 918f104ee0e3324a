//! What the gRPC health service says about the server.
//!
//! Load balancers and the CLI ask `grpc.health.v1.Health` whether to send
//! work here. The answer is the store's: while it fails (a full disk, an I/O
//! error, a database that stays busy) a created study could not be stored
//! and a running one could not save its windows, so both the overall service
//! (`""`) and `rmuq.v1.Studies` report NOT_SERVING; they report SERVING again
//! once a probe write succeeds. A shutdown reports NOT_SERVING for good.

use rmuq_proto::v1::studies_server::SERVICE_NAME;
use tonic_health::ServingStatus;
use tonic_health::server::HealthReporter;

#[derive(Clone)]
pub struct Health {
    reporter: HealthReporter,
}

impl Health {
    pub fn new(reporter: HealthReporter) -> Health {
        Health { reporter }
    }

    /// Sets both names at once, so that no client sees them disagree for long.
    pub async fn set(&self, serving: bool) {
        let status = if serving { ServingStatus::Serving } else { ServingStatus::NotServing };
        self.reporter.set_service_status("", status).await;
        self.reporter.set_service_status(SERVICE_NAME, status).await;
    }
}
