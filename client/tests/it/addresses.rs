//! The client's addresses and credentials: `unix://` to a socket, `https://`
//! with a CA file and a token, and the refusals that keep a token off the
//! network in plaintext.

use std::time::Duration;

use rmuq_client::Error;
use rmuq_client::client::{Client, Options};
use rmuq_server::store::sqlite::SqliteStore;
use rmuq_server::store::{NewToken, Store};
use rmuq_server::transport::TlsFiles;

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap()
}

#[test]
fn https_with_a_test_ca_and_a_token_works_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let key = rcgen::KeyPair::generate().unwrap();
    let cert = rcgen::CertificateParams::new(vec!["localhost".to_string()]).unwrap().self_signed(&key).unwrap();
    let (cert_path, key_path) = (dir.path().join("server.crt"), dir.path().join("server.key"));
    std::fs::write(&cert_path, cert.pem()).unwrap();
    std::fs::write(&key_path, key.serialize_pem()).unwrap();
    let config = rmuq_server::Config {
        socket: Some(dir.path().join("rmuq.sock")),
        listen: Some("127.0.0.1:0".parse().unwrap()),
        tls: Some(TlsFiles { cert: cert_path.clone(), key: key_path, client_ca: None }),
        db: dir.path().join("server.db"),
        threads: 1,
        shutdown_grace: Duration::from_secs(2),
        ..rmuq_server::Config::default()
    };
    let runtime = runtime();
    let token = rmuq_server::token::generate().unwrap();
    let server = runtime.block_on(async {
        let store = SqliteStore::open(&config.db).await.unwrap();
        let new =
            NewToken { hash: rmuq_server::token::hash(&token), owner: "remote".into(), admin: false, create_time: 1 };
        store.insert_token(new).await.unwrap();
        store.close().await.unwrap();
        rmuq_server::start(config).await.unwrap()
    });
    let url = format!("https://localhost:{}", server.tcp_addr().unwrap().port());
    runtime.block_on(async {
        let trusted = Options { token: Some(token.clone()), tls_ca: Some(cert_path.clone()), ..Options::default() };
        let client = Client::connect(&url, trusted).await.unwrap();
        let study = rmuq::Study::from_toml(crate::common::TINY_COMPARE).unwrap();
        let created = client.create(&study, &Default::default()).await.unwrap();
        assert_eq!(created.owner, "remote");

        let no_token = Options { tls_ca: Some(cert_path.clone()), ..Options::default() };
        match Client::connect(&url, no_token).await.unwrap().get(&created.id).await {
            Err(Error::Refused(m)) => assert!(m.contains("TOKEN_REQUIRED"), "{m}"),
            other => panic!("expected a refusal, got {other:?}"),
        }
        // Without the CA the server's certificate is not trusted: nothing is sent.
        let untrusting = Options { token: Some(token.clone()), ..Options::default() };
        let outcome = match Client::connect(&url, untrusting).await {
            Err(e) => Err(e),
            Ok(client) => client.get(&created.id).await.map(|_| ()),
        };
        assert!(outcome.is_err(), "a self-signed certificate is not trusted without --tls-ca");
    });
    runtime.block_on(server.shutdown());
}

#[test]
fn a_token_is_never_sent_in_plaintext_off_loopback() {
    let runtime = runtime();
    let with_token = Options { token: Some("rmuq_x".into()), ..Options::default() };
    // 192.0.2.0/24 is documentation space: refused before any connection is tried.
    match runtime.block_on(Client::connect("http://192.0.2.1:50051", with_token.clone())) {
        Err(Error::Invalid(m)) => assert!(m.contains("never sent in plaintext"), "{m}"),
        other => panic!("expected a refusal, got {:?}", other.map(|_| ())),
    }
    match runtime.block_on(Client::connect("unix://", Options::default())) {
        Err(Error::Invalid(m)) => assert!(m.contains("absolute path"), "{m}"),
        other => panic!("expected a refusal, got {:?}", other.map(|_| ())),
    }
    match runtime.block_on(Client::connect("ftp://localhost:1", Options::default())) {
        Err(Error::Invalid(m)) => assert!(m.contains("unknown scheme"), "{m}"),
        other => panic!("expected a refusal, got {:?}", other.map(|_| ())),
    }
    let missing = tempfile::tempdir().unwrap().path().join("none.sock");
    match runtime.block_on(Client::connect(&format!("unix://{}", missing.display()), Options::default())) {
        Err(Error::Unreachable(m)) => assert!(m.contains("no rmuq server answers at unix://"), "{m}"),
        other => panic!("expected unreachable, got {:?}", other.map(|_| ())),
    }
}

#[test]
fn a_token_file_gives_its_first_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("token");
    std::fs::write(&path, "rmuq_abc \nignored\n").unwrap();
    assert_eq!(rmuq_client::client::read_token_file(&path).unwrap(), "rmuq_abc");
    std::fs::write(&path, "\n").unwrap();
    assert!(matches!(rmuq_client::client::read_token_file(&path), Err(Error::Invalid(_))));
}
