//! TLS on the TCP listener, end to end, with a certificate made in the test:
//! a client that trusts it gets through with its token, one that does not
//! trust it never sends the token, and a listener that requires client
//! certificates refuses a client without one.

use std::path::Path;

use rmuq_proto::StudiesClient;
use rmuq_proto::v1;
use rmuq_server::transport::TlsFiles;
use tonic::Code;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Identity};

use crate::support::*;

struct Pki {
    ca_pem: String,
    ca: rcgen::Issuer<'static, rcgen::KeyPair>,
}

impl Pki {
    fn new() -> Pki {
        let mut params = rcgen::CertificateParams::new(Vec::<String>::new()).unwrap();
        params.is_ca = rcgen::IsCa::Ca(rcgen::BasicConstraints::Unconstrained);
        params.distinguished_name.push(rcgen::DnType::CommonName, "rmuq test CA");
        let key = rcgen::KeyPair::generate().unwrap();
        let cert = params.self_signed(&key).unwrap();
        Pki { ca_pem: cert.pem(), ca: rcgen::Issuer::new(params, key) }
    }

    /// A certificate for `names`, signed by the CA: (certificate PEM, key PEM).
    fn issue(&self, names: &[&str]) -> (String, String) {
        let params = rcgen::CertificateParams::new(names.iter().map(|n| n.to_string()).collect::<Vec<_>>()).unwrap();
        let key = rcgen::KeyPair::generate().unwrap();
        let cert = params.signed_by(&key, &self.ca).unwrap();
        (cert.pem(), key.serialize_pem())
    }
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

async fn tls_server(pki: &Pki, client_ca: bool) -> (TestServer, String) {
    let files = tempfile::tempdir().unwrap();
    let (cert, key) = pki.issue(&["localhost"]);
    let tls = TlsFiles {
        cert: write(files.path(), "server.crt", &cert),
        key: write(files.path(), "server.key", &key),
        client_ca: client_ca.then(|| write(files.path(), "ca.crt", &pki.ca_pem)),
    };
    let server = TestServer::start(move |c| c.tls = Some(tls)).await;
    assert!(server.handle.tls());
    let url = format!("https://localhost:{}", server.handle.tcp_addr().unwrap().port());
    drop(files);
    (server, url)
}

async fn channel(url: &str, tls: ClientTlsConfig) -> Result<Channel, tonic::transport::Error> {
    Channel::from_shared(url.to_string()).unwrap().tls_config(tls).unwrap().connect().await
}

#[tokio::test]
async fn tls_carries_tokens_to_a_trusted_server_only() {
    let pki = Pki::new();
    let (server, url) = tls_server(&pki, false).await;
    let trusting = ClientTlsConfig::new().ca_certificate(Certificate::from_pem(&pki.ca_pem)).domain_name("localhost");
    let mut client = StudiesClient::with_interceptor(channel(&url, trusting).await.unwrap(), Bearer);
    let created = client.create_study(from("ann", create_request(SMALL))).await.unwrap().into_inner();
    assert_eq!(created.owner, "ann");
    let unauthenticated = StudiesClient::new(
        channel(
            &url,
            ClientTlsConfig::new().ca_certificate(Certificate::from_pem(&pki.ca_pem)).domain_name("localhost"),
        )
        .await
        .unwrap(),
    )
    .get_study(v1::GetStudyRequest { name: created.name.clone() })
    .await
    .unwrap_err();
    assert_eq!(unauthenticated.code(), Code::Unauthenticated, "TLS is no substitute for a token");

    // A client that does not trust the certificate fails the handshake.
    let other = Pki::new();
    let distrusting =
        ClientTlsConfig::new().ca_certificate(Certificate::from_pem(&other.ca_pem)).domain_name("localhost");
    let failed = match channel(&url, distrusting).await {
        Err(_) => true,
        Ok(channel) => StudiesClient::new(channel).get_study(v1::GetStudyRequest { name: created.name }).await.is_err(),
    };
    assert!(failed, "an untrusted certificate is refused");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn a_required_client_certificate_is_checked() {
    let pki = Pki::new();
    let (server, url) = tls_server(&pki, true).await;
    let base = || ClientTlsConfig::new().ca_certificate(Certificate::from_pem(&pki.ca_pem)).domain_name("localhost");
    let without = match channel(&url, base()).await {
        Err(_) => true,
        Ok(channel) => StudiesClient::with_interceptor(channel, Bearer)
            .get_study(v1::GetStudyRequest { name: "studies/1".into() })
            .await
            .is_err_and(|s| s.code() != Code::NotFound),
    };
    assert!(without, "no client certificate, no call");
    let (cert, key) = pki.issue(&["ann-laptop"]);
    let with = base().identity(Identity::from_pem(cert, key));
    let mut client = StudiesClient::with_interceptor(channel(&url, with).await.unwrap(), Bearer);
    let missing = client.get_study(from("ann", v1::GetStudyRequest { name: "studies/1".into() })).await.unwrap_err();
    assert_eq!(missing.code(), Code::NotFound, "through TLS with a client certificate and a token");
    server.handle.shutdown().await;
}
