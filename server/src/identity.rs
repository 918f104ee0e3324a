//! Who is calling: the one place a request's owner is decided.
//!
//! A header is whatever the client writes, so it proves nothing. The server
//! therefore takes the owner from what the client cannot forge: on the Unix
//! socket, the kernel's peer credentials of the connecting process (its
//! uid, read once per connection by tonic as `UdsConnectInfo`); on TCP, the
//! owner of the bearer token in `authorization`, looked up by its hash in
//! the store on every request, so that a revoked token stops working at its
//! next request without a restart. `x-rmuq-owner` is still accepted when it
//! names the caller (older scripts send it), and refused when it names
//! anyone else, so that `--owner mallory` fails loudly instead of silently
//! acting as someone else.

use std::sync::Arc;

use rmuq_proto::OWNER_HEADER;
use rmuq_proto::error::{self, reason};
use serde::Deserialize;
use tonic::transport::server::UdsConnectInfo;
use tonic::{Code, Request, Status};
use tracing::info;

use crate::os_user;
use crate::record;
use crate::status::{not_found, store_failed};
use crate::store::{Store, StudyId, StudyRow};
use crate::token;

/// The authenticated caller of one request.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Caller {
    /// The owner name studies are created under and checked against.
    pub owner: String,
    /// May cancel and delete every owner's studies, read every study, and
    /// is exempt from the priority ceiling.
    pub admin: bool,
}

impl Caller {
    /// Whether the caller may cancel or delete a study of `owner`.
    pub fn may_change(&self, owner: &str) -> bool {
        self.admin || self.owner == owner
    }
}

/// Which studies a caller may read (get, list, watch).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Visibility {
    /// Every authenticated caller reads every study (a group sharing a workstation).
    #[default]
    All,
    /// A caller reads only their own studies; admins read all.
    Owner,
}

/// Who is an admin and who sees what (`[access]` in the config file).
#[derive(Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Access {
    /// Which studies a caller may read.
    pub visibility: Visibility,
    /// Operating-system users who are admins on the socket (besides root and
    /// the server's own user).
    pub admins: Vec<String>,
    /// Members of this operating-system group are admins on the socket.
    pub admin_group: Option<String>,
}

impl Access {
    /// Whether `caller` may read (get, list, watch) a study of `owner`.
    pub fn may_read(&self, caller: &Caller, owner: &str) -> bool {
        self.visibility == Visibility::All || caller.admin || caller.owner == owner
    }

    /// The owner filter of a listing by `caller` that asked for `requested`
    /// (`None`: every owner), or [`Invisible`] when nothing it asked for is
    /// visible to it (another owner's studies under owner visibility).
    pub fn listing_owner(&self, caller: &Caller, requested: Option<String>) -> Result<Option<String>, Invisible> {
        if self.visibility == Visibility::All || caller.admin {
            return Ok(requested);
        }
        match requested {
            Some(owner) if owner != caller.owner => Err(Invisible),
            _ => Ok(Some(caller.owner.clone())),
        }
    }
}

/// A listing of another owner's studies, which the caller may not see.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Invisible;

/// The study `id` if `caller` may read it (another owner's study is "not
/// found" under owner visibility): the rule of every front end.
pub async fn readable(store: &dyn Store, access: &Access, caller: &Caller, id: StudyId) -> Result<StudyRow, Status> {
    let row = store.get(id).await.map_err(store_failed)?.ok_or_else(|| not_found(id))?;
    if !access.may_read(caller, &row.owner) {
        return Err(not_found(id));
    }
    Ok(row)
}

/// The study `id` if `caller` may `verb` it (cancel, delete): its owner or an admin.
pub async fn changeable(
    store: &dyn Store,
    access: &Access,
    caller: &Caller,
    id: StudyId,
    verb: &str,
) -> Result<StudyRow, Status> {
    let row = readable(store, access, caller, id).await?;
    if !caller.may_change(&row.owner) {
        info!(study = id, by = %caller.owner, owner = %row.owner, verb, "refused: not the owner");
        return Err(error::status(
            Code::PermissionDenied,
            reason::NOT_OWNER,
            format!("only the owner ({}) or an admin may {verb} {}", row.owner, record::name(id)),
        ));
    }
    Ok(row)
}

/// The listener a request arrived on: it decides how the caller is known.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Via {
    /// The Unix socket: peer credentials.
    Socket,
    /// TCP (plain or TLS): a bearer token.
    Tcp,
}

/// Decides the caller of each request on one listener.
#[derive(Clone)]
pub struct Identify {
    pub via: Via,
    pub store: Arc<dyn Store>,
    pub access: Arc<Access>,
    /// The server's own uid: its user administers its own server.
    pub server_uid: u32,
}

impl Identify {
    /// The caller of `request`, or UNAUTHENTICATED / PERMISSION_DENIED.
    pub async fn caller<T>(&self, request: &Request<T>) -> Result<Caller, Status> {
        let caller = match self.via {
            Via::Socket => self.socket_caller(request)?,
            Via::Tcp => self.token_caller(request).await?,
        };
        if let Some(claimed) = request.metadata().get(OWNER_HEADER) {
            let claimed = claimed.to_str().unwrap_or("").trim();
            if !claimed.is_empty() && claimed != caller.owner {
                return Err(error::status(
                    Code::PermissionDenied,
                    reason::OWNER_MISMATCH,
                    format!(
                        "{OWNER_HEADER} names {claimed:?} but this request comes from {:?}; the owner is the {} \
                         and cannot be chosen (drop --owner)",
                        caller.owner,
                        match self.via {
                            Via::Socket => "operating-system user of the connecting process",
                            Via::Tcp => "owner of the bearer token",
                        }
                    ),
                ));
            }
        }
        Ok(caller)
    }

    fn socket_caller<T>(&self, request: &Request<T>) -> Result<Caller, Status> {
        let cred = request.extensions().get::<UdsConnectInfo>().and_then(|info| info.peer_cred);
        let Some(cred) = cred else {
            // Linux always reports peer credentials on a Unix socket; without
            // them the caller is unknown, and an unknown caller is refused.
            return Err(error::status(
                Code::Unauthenticated,
                reason::TOKEN_REQUIRED,
                "the kernel reported no credentials for this socket connection",
            ));
        };
        let owner = os_user::name_of(cred.uid());
        let admin = cred.uid() == 0
            || cred.uid() == self.server_uid
            || self.access.admins.contains(&owner)
            || self
                .access
                .admin_group
                .as_deref()
                .and_then(os_user::gid_of)
                .is_some_and(|group| os_user::in_group(&owner, cred.gid(), group));
        Ok(Caller { owner, admin })
    }

    async fn token_caller<T>(&self, request: &Request<T>) -> Result<Caller, Status> {
        let token = bearer_token(request)?;
        token_caller(self.store.as_ref(), token).await
    }

    /// How `request`'s caller proved who they are: the token's hash on TCP
    /// (so that whatever acts for them later can check it is still
    /// unrevoked), the kernel's word on the socket. Call after [`Identify::caller`].
    pub fn proof<T>(&self, request: &Request<T>) -> Proof {
        match (self.via, bearer_token(request)) {
            (Via::Tcp, Ok(token)) => Proof::Token(token::hash(token)),
            _ => Proof::Peer,
        }
    }
}

/// What vouches for a caller beyond one request (see [`Identify::proof`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Proof {
    /// The socket's peer credentials, read when the caller connected.
    Peer,
    /// A bearer token, by its SHA-256: looked up again on every use.
    Token([u8; 32]),
}

fn token_invalid(message: &str) -> Status {
    error::status(Code::Unauthenticated, reason::TOKEN_INVALID, message)
}

/// The token of an `authorization: Bearer TOKEN` header.
fn bearer_token<T>(request: &Request<T>) -> Result<&str, Status> {
    let Some(value) = request.metadata().get("authorization") else {
        return Err(error::status(
            Code::Unauthenticated,
            reason::TOKEN_REQUIRED,
            "a TCP connection needs `authorization: Bearer TOKEN` (an operator creates one with \
             `rmuq-server token create --owner NAME`; clients read it from RMUQ_TOKEN or --token-file)",
        ));
    };
    let text = value.to_str().map_err(|_| token_invalid("the authorization header is not printable ASCII"))?;
    text.strip_prefix("Bearer ")
        .map(str::trim)
        .ok_or_else(|| token_invalid("the authorization header must be `Bearer TOKEN`"))
}

/// The caller a bearer token's text names: refused when malformed, unknown or revoked.
pub async fn token_caller(store: &dyn Store, token: &str) -> Result<Caller, Status> {
    if !token::well_formed(token) {
        return Err(token_invalid(&format!("malformed token: an rmuq token is `{}` and 64 hex digits", token::PREFIX)));
    }
    token_hash_caller(store, &token::hash(token)).await
}

/// The caller the token hashing to `hash` names, as of now: a token revoked
/// since is refused at its next use.
pub async fn token_hash_caller(store: &dyn Store, hash: &[u8; 32]) -> Result<Caller, Status> {
    match store.token_by_hash(hash).await.map_err(store_failed)? {
        None => Err(token_invalid("unknown token: it was never created on this server")),
        Some(row) if row.revoke_time.is_some() => {
            Err(token_invalid(&format!("token {} (of {}) was revoked", row.id, row.owner)))
        }
        Some(row) => Ok(Caller { owner: row.owner, admin: row.admin }),
    }
}
