//! Who a browser is: one-time login codes and the sessions they open.
//!
//! A browser cannot show the kernel's peer credentials or hold a bearer
//! token safely in script, so the dashboard trades proof for a session:
//! `rmuq ui` (authenticated as every gRPC call is) asks for a one-time code,
//! and the browser that brings the code back within [`CODE_TTL`] gets a
//! random session id in an HttpOnly cookie; a remote user may paste a
//! token into the login form instead. Both secrets are kept only as their
//! SHA-256 (a lookup by hash leaks nothing through its timing), in memory:
//! a restart logs every browser out, which costs one `rmuq ui`.
//!
//! A session keeps the [`Proof`] it was opened with, so that a session
//! opened with a token ends as soon as the token is revoked, exactly when
//! a gRPC call with it would be refused.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use sha2::{Digest, Sha256};
use tonic::Status;

use crate::identity::{Caller, Proof};

/// How long a login code may wait for its browser.
pub const CODE_TTL: Duration = Duration::from_secs(60);
/// How long a session lasts after its login.
pub const SESSION_TTL: Duration = Duration::from_secs(12 * 3600);
/// Codes waiting at once; more are refused until some expire or are used.
const MAX_CODES: usize = 1_024;
/// Sessions open at once.
const MAX_SESSIONS: usize = 4_096;

/// The caller a code or a session stands for, and what vouched for them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Who {
    pub caller: Caller,
    pub proof: Proof,
}

struct Entry {
    who: Who,
    expires: Instant,
}

/// Codes and sessions of one server.
#[derive(Default)]
pub struct Sessions {
    codes: Mutex<HashMap<[u8; 32], Entry>>,
    sessions: Mutex<HashMap<[u8; 32], Entry>>,
}

/// A fresh secret: 256 random bits, in hex.
fn secret() -> Result<String, Status> {
    let mut bits = [0u8; 32];
    getrandom::fill(&mut bits).map_err(|e| Status::internal(format!("no random bits from the system: {e}")))?;
    Ok(bits.iter().map(|b| format!("{b:02x}")).collect())
}

fn key(secret: &str) -> [u8; 32] {
    Sha256::digest(secret.as_bytes()).into()
}

/// Stores `who` under a fresh secret valid for `ttl`, in a map of at most `max`.
fn insert(map: &Mutex<HashMap<[u8; 32], Entry>>, who: Who, ttl: Duration, max: usize) -> Result<String, Status> {
    let text = secret()?;
    let now = Instant::now();
    let mut map = map.lock().unwrap_or_else(|e| e.into_inner());
    if map.len() >= max {
        map.retain(|_, e| e.expires > now);
    }
    if map.len() >= max {
        return Err(Status::resource_exhausted(format!(
            "the dashboard already holds {max} logins; retry once some have expired"
        )));
    }
    map.insert(key(&text), Entry { who, expires: now + ttl });
    Ok(text)
}

impl Sessions {
    /// A one-time login code for `who`.
    pub fn issue_code(&self, who: Who) -> Result<String, Status> {
        insert(&self.codes, who, CODE_TTL, MAX_CODES)
    }

    /// Whoever `code` was issued for, once: the code is gone afterwards,
    /// used or expired.
    pub fn redeem_code(&self, code: &str) -> Option<Who> {
        let entry = self.codes.lock().unwrap_or_else(|e| e.into_inner()).remove(&key(code))?;
        (entry.expires > Instant::now()).then_some(entry.who)
    }

    /// Opens a session for `who`; its id goes into the cookie.
    pub fn open(&self, who: Who) -> Result<String, Status> {
        insert(&self.sessions, who, SESSION_TTL, MAX_SESSIONS)
    }

    /// The session with id `id`, unless it expired.
    pub fn get(&self, id: &str) -> Option<Who> {
        let mut sessions = self.sessions.lock().unwrap_or_else(|e| e.into_inner());
        let k = key(id);
        match sessions.get(&k) {
            Some(entry) if entry.expires > Instant::now() => Some(entry.who.clone()),
            Some(_) => {
                sessions.remove(&k);
                None
            }
            None => None,
        }
    }

    pub fn close(&self, id: &str) {
        self.sessions.lock().unwrap_or_else(|e| e.into_inner()).remove(&key(id));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ann() -> Who {
        Who { caller: Caller { owner: "ann".into(), admin: false }, proof: Proof::Peer }
    }

    #[test]
    fn a_code_works_once_and_opens_a_session() {
        let sessions = Sessions::default();
        let code = sessions.issue_code(ann()).unwrap();
        assert_eq!(code.len(), 64);
        assert_eq!(sessions.redeem_code(&code), Some(ann()));
        assert_eq!(sessions.redeem_code(&code), None, "single use");
        assert_eq!(sessions.redeem_code("0".repeat(64).as_str()), None);
        let id = sessions.open(ann()).unwrap();
        assert_ne!(id, code);
        assert_eq!(sessions.get(&id), Some(ann()));
        assert_eq!(sessions.get(&code), None, "a code is no session id");
        sessions.close(&id);
        assert_eq!(sessions.get(&id), None);
    }

    #[test]
    fn an_expired_code_is_refused() {
        let sessions = Sessions::default();
        let code = secret().unwrap();
        let expired = Entry { who: ann(), expires: Instant::now() - Duration::from_millis(1) };
        sessions.codes.lock().unwrap().insert(key(&code), expired);
        assert_eq!(sessions.redeem_code(&code), None);
        assert!(sessions.codes.lock().unwrap().is_empty(), "gone once tried");
    }
}
