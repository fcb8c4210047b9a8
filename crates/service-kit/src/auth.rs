//! Sites and tokens: who may call a service, on behalf of which site.
//!
//! A deployment serves one or more **sites** (a school, a ward); each site's profiles,
//! sessions and logs are its own. `--auth FILE` names the sites and their tokens
//! ([`Auth::load`], format below); each token has **scopes**:
//! - `robot`: turns and the robot's compatible endpoints, identification, the recorder;
//! - `enrol`: create profiles, enrol voices, read and change one profile;
//! - `admin`: list, export and delete profiles, the audit log, the dashboard's data.
//!
//! A request carries its token as `Authorization: Bearer TOKEN` or, for a robot client
//! whose configuration holds only an address and a port, as a path prefix:
//! `/site/TOKEN/CAIR_hub` is `/CAIR_hub` with that token ([`SITE_PREFIX`]). The prefix is
//! removed before routing, so every route takes both forms.
//!
//! Tokens are stored as their SHA-256 (hex); they are long random strings ([`new_token`]),
//! so a fast hash is enough (nothing to brute-force), and the digest of a presented token is
//! compared with every stored one in constant time (`subtle`).
//!
//! Without `--auth` every caller is the one [`LOCAL_SITE`] with every scope, and services
//! refuse to listen beyond loopback unless told `--insecure`
//! ([`crate::protect::check_bind`]).
//!
//! The check is here and only here: [`require`] wraps a service's router with the
//! service's table of which route needs which scope ([`Access`]); handlers read the caller
//! with the [`Caller`] extractor. Every refusal is one [`AuthError`], answered 401/403 JSON.
//!
//! ```toml
//! # cair serve --auth sites.toml
//! [[site]]
//! name = "school-a"
//! max_sessions = 5000          # optional: session logs kept at most
//! max_log_bytes = 500_000_000  # optional: bytes of session logs at most
//!
//! [[site.token]]
//! name = "pepper-1"            # who: written in the audit log
//! sha256 = "9f86d08..."        # `cair auth token` prints a new token and this line
//! scopes = ["robot"]
//! ```

use std::path::Path;
use std::sync::Arc;

use axum::Router;
use axum::extract::{FromRequestParts, Request};
use axum::http::request::Parts;
use axum::http::{HeaderValue, Method, StatusCode, Uri, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

/// The site of every caller when no `--auth` file is given.
pub const LOCAL_SITE: &str = "local";

/// The path prefix that carries a token: `/site/TOKEN/...`.
pub const SITE_PREFIX: &str = "/site/";

/// What a token may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scope {
    /// Turns, the compatible endpoints, identification, the recorder.
    Robot,
    /// Creating profiles and enrolling voices.
    Enrol,
    /// Listing, exporting and deleting profiles; audit log; dashboard data.
    Admin,
}

impl Scope {
    /// The spelling in the auth file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Robot => "robot",
            Self::Enrol => "enrol",
            Self::Admin => "admin",
        }
    }
}

/// What a route needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Anyone (health, static pages, the API description).
    Public,
    /// A token of some site with this scope.
    Needs(Scope),
}

/// Whether `name` may name a site: 1-64 of `a-z`, `0-9`, `-`, `_` (it names a folder).
pub fn valid_site_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-' || b == b'_')
}

/// One site's settings from the auth file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SiteSettings {
    /// The site's name.
    pub name: String,
    /// Session logs the site may keep; `None`: the server's default.
    pub max_sessions: Option<u64>,
    /// Bytes of session logs the site may keep; `None`: the server's default.
    pub max_log_bytes: Option<u64>,
}

struct TokenRecord {
    digest: [u8; 32],
    site: Arc<str>,
    actor: Arc<str>,
    scopes: Vec<Scope>,
}

/// The sites and tokens of an auth file.
pub struct Auth {
    tokens: Vec<TokenRecord>,
    sites: Vec<SiteSettings>,
}

impl std::fmt::Debug for Auth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never the digests.
        f.debug_struct("Auth")
            .field("sites", &self.sites)
            .field("tokens", &self.tokens.len())
            .finish()
    }
}

/// Why an auth file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum AuthFileError {
    /// The file cannot be read.
    #[error("cannot read the auth file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not TOML of the expected shape, or a value is wrong.
    #[error("auth file {path}: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong, naming the site or token.
        message: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileShape {
    #[serde(default)]
    site: Vec<SiteShape>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SiteShape {
    name: String,
    #[serde(default)]
    max_sessions: Option<u64>,
    #[serde(default)]
    max_log_bytes: Option<u64>,
    #[serde(default)]
    token: Vec<TokenShape>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TokenShape {
    name: String,
    sha256: String,
    scopes: Vec<Scope>,
}

fn parse_digest(digest: &str) -> Option<[u8; 32]> {
    let mut out = [0u8; 32];
    hex::decode_to_slice(digest.trim(), &mut out).ok()?;
    Some(out)
}

/// The SHA-256 of a token, in hex: what the auth file stores.
pub fn hash_token(token: &str) -> String {
    hex::encode(Sha256::digest(token.as_bytes()))
}

/// 256 random bits from the OS-seeded CSPRNG: a token's, a session key's.
pub fn random_key() -> [u8; 32] {
    use rand::RngCore;
    let mut bytes = [0u8; 32];
    rand::rng().fill_bytes(&mut bytes);
    bytes
}

/// A new random token: `cair_` and 64 hex digits ([`random_key`]).
pub fn new_token() -> String {
    format!("cair_{}", hex::encode(random_key()))
}

/// The largest auth file read: thousands of tokens take a few hundred KB.
const MAX_AUTH_FILE_BYTES: u64 = 1 << 20;

/// Whether a presented token may be a token at all (bounded, URL- and header-safe).
fn plausible_token(token: &str) -> bool {
    (16..=256).contains(&token.len())
        && token
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_' || b == b'.')
}

impl Auth {
    /// Reads and checks an auth file.
    pub fn load(path: &Path) -> Result<Self, AuthFileError> {
        use crate::files::{CappedReadError, read_text_capped};
        let origin = path.display().to_string();
        // Bounded: TOML's error quotes the offending line, however long.
        let text = read_text_capped(path, MAX_AUTH_FILE_BYTES).map_err(|e| match e {
            CappedReadError::Io(source) => AuthFileError::Read {
                path: origin.clone(),
                source,
            },
            other => AuthFileError::Invalid {
                path: origin.clone(),
                message: format!("is {other}: not an auth file"),
            },
        })?;
        Self::parse(&text, &origin)
    }

    /// Checks the text of an auth file; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, AuthFileError> {
        let invalid = |message: String| AuthFileError::Invalid {
            path: origin.to_owned(),
            message,
        };
        let shape: FileShape = toml::from_str(text).map_err(|e| invalid(e.to_string()))?;
        if shape.site.is_empty() {
            return Err(invalid("names no [[site]]".into()));
        }
        let mut tokens = Vec::new();
        let mut sites = Vec::new();
        for site in shape.site {
            if !valid_site_name(&site.name) {
                return Err(invalid(format!(
                    "site name {:?} is not 1-64 of a-z, 0-9, '-', '_'",
                    site.name
                )));
            }
            if sites.iter().any(|s: &SiteSettings| s.name == site.name) {
                return Err(invalid(format!("site {:?} is named twice", site.name)));
            }
            let site_name: Arc<str> = Arc::from(site.name.as_str());
            for token in site.token {
                let digest = parse_digest(&token.sha256).ok_or_else(|| {
                    invalid(format!(
                        "site {:?}, token {:?}: sha256 is not 64 hex digits",
                        site.name, token.name
                    ))
                })?;
                if token.name.is_empty()
                    || token.name.len() > 64
                    || token.name.chars().any(char::is_control)
                {
                    return Err(invalid(format!(
                        "site {:?}: a token name must be 1-64 printable characters",
                        site.name
                    )));
                }
                // The name is who the audit log says made a change: two tokens of one name
                // would make its rows ambiguous.
                if tokens
                    .iter()
                    .any(|t: &TokenRecord| *t.actor == *format!("{}/{}", site.name, token.name))
                {
                    return Err(invalid(format!(
                        "site {:?}: two tokens are named {:?}",
                        site.name, token.name
                    )));
                }
                if token.scopes.is_empty() {
                    return Err(invalid(format!(
                        "site {:?}, token {:?}: no scopes (robot, enrol, admin)",
                        site.name, token.name
                    )));
                }
                if tokens
                    .iter()
                    .any(|t: &TokenRecord| bool::from(t.digest[..].ct_eq(&digest[..])))
                {
                    return Err(invalid(format!(
                        "site {:?}, token {:?}: the same token is listed twice",
                        site.name, token.name
                    )));
                }
                tokens.push(TokenRecord {
                    digest,
                    site: site_name.clone(),
                    actor: Arc::from(format!("{}/{}", site.name, token.name)),
                    scopes: token.scopes,
                });
            }
            sites.push(SiteSettings {
                name: site.name,
                max_sessions: site.max_sessions,
                max_log_bytes: site.max_log_bytes,
            });
        }
        if tokens.is_empty() {
            return Err(invalid("lists no token".into()));
        }
        Ok(Self { tokens, sites })
    }

    /// The caller a token stands for; `None` for an unknown token. Every stored digest is
    /// compared (in constant time), so the time taken does not depend on which one matched.
    pub fn authenticate(&self, token: &str) -> Option<Principal> {
        if !plausible_token(token) {
            return None;
        }
        let digest: [u8; 32] = Sha256::digest(token.as_bytes()).into();
        let mut found = None;
        for record in &self.tokens {
            if bool::from(record.digest[..].ct_eq(&digest[..])) {
                found = Some(record);
            }
        }
        found.map(|record| Principal {
            site: record.site.clone(),
            actor: record.actor.clone(),
            scopes: record.scopes.clone(),
            token: Some(Arc::from(token)),
        })
    }

    /// A site's settings.
    pub fn site(&self, name: &str) -> Option<&SiteSettings> {
        self.sites.iter().find(|s| s.name == name)
    }
}

/// Who is calling: a token of a site, or the local caller when there is no auth file.
#[derive(Clone, PartialEq, Eq)]
pub struct Principal {
    /// The site whose data the call sees and changes.
    pub site: Arc<str>,
    /// `site/token-name` (or `local`): who, for the audit log.
    pub actor: Arc<str>,
    scopes: Vec<Scope>,
    /// The token as presented, to call the services behind this one on the caller's
    /// behalf ([`Principal::bearer`]); never logged.
    token: Option<Arc<str>>,
}

impl std::fmt::Debug for Principal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never the token.
        f.debug_struct("Principal")
            .field("site", &self.site)
            .field("actor", &self.actor)
            .field("scopes", &self.scopes)
            .finish_non_exhaustive()
    }
}

impl Principal {
    /// The caller of a server without an auth file: the local site, every scope.
    pub fn local() -> Self {
        Self {
            site: Arc::from(LOCAL_SITE),
            actor: Arc::from(LOCAL_SITE),
            scopes: vec![Scope::Robot, Scope::Enrol, Scope::Admin],
            token: None,
        }
    }

    /// Whether the caller holds `scope`.
    pub fn has(&self, scope: Scope) -> bool {
        self.scopes.contains(&scope)
    }

    /// `request` on this caller's behalf: its token passed on, if it had one.
    pub fn on_behalf(&self, request: reqwest::RequestBuilder) -> reqwest::RequestBuilder {
        match &self.token {
            Some(token) => request.bearer_auth(token),
            None => request,
        }
    }
}

/// The `--auth FILE` flag of the services that check tokens.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct AuthArgs {
    /// The sites and their tokens (TOML; `cair auth token` makes the lines): every call then
    /// needs a token, and sees only its site.
    #[arg(
        long = "auth",
        id = "auth",
        env = "CAIR_AUTH_FILE",
        value_name = "FILE"
    )]
    pub file: Option<std::path::PathBuf>,
}

impl AuthArgs {
    /// The auth file, read and checked; `None` without `--auth`.
    pub fn load(&self) -> Result<Option<Arc<Auth>>, AuthFileError> {
        self.file
            .as_deref()
            .map(|path| Auth::load(path).map(Arc::new))
            .transpose()
    }
}

/// The routes every service gets from this crate, public on each: they hold no data.
pub const KIT_ROUTES: [&str; 3] = ["/health", "/ready", "/openapi.json"];

/// The answers of a route that needs a token, for its OpenAPI responses
/// (`responses(..., Refusals)`): only when the service runs with `--auth`.
#[derive(utoipa::IntoResponses)]
pub enum Refusals {
    /// No token, or one no site has.
    #[response(
        status = 401,
        description = "`token_required`, `bad_token` (with `--auth` only)"
    )]
    Unauthorized(crate::ErrorBody),
    /// A known token without the route's scope.
    #[response(
        status = 403,
        description = "`scope_required`: the token lacks this route's scope"
    )]
    Forbidden(crate::ErrorBody),
}

/// Every way a request can fail authentication or authorisation.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AuthError {
    /// No token in the request.
    #[error(
        "this route needs a token with the {0} scope: send `Authorization: Bearer TOKEN` or prefix the path with /site/TOKEN"
    )]
    MissingToken(&'static str),
    /// A token that no site has.
    #[error("the token is not one of this server's")]
    UnknownToken,
    /// A known token without the scope the route needs.
    #[error("the token of {actor} lacks the {needed} scope this route needs")]
    MissingScope {
        /// `site/token-name`.
        actor: String,
        /// The scope needed.
        needed: &'static str,
    },
    /// A handler asked for the caller on a route the table left public (a bug).
    #[error("the caller is unknown on this route")]
    NoCaller,
}

impl AuthError {
    fn status(&self) -> StatusCode {
        match self {
            Self::MissingToken(_) | Self::UnknownToken | Self::NoCaller => StatusCode::UNAUTHORIZED,
            Self::MissingScope { .. } => StatusCode::FORBIDDEN,
        }
    }

    fn name(&self) -> &'static str {
        match self {
            Self::MissingToken(_) => "token_required",
            Self::UnknownToken => "bad_token",
            Self::MissingScope { .. } => "scope_required",
            Self::NoCaller => "token_required",
        }
    }
}

impl IntoResponse for AuthError {
    fn into_response(self) -> Response {
        let status = self.status();
        crate::log_rejection(status, self.name(), &self);
        let mut response = crate::error_response(status, self.name(), self.to_string());
        if status == StatusCode::UNAUTHORIZED {
            response.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"cair\""),
            );
        }
        response
    }
}

/// The caller of a request, for handlers: `Caller(principal)`.
#[derive(Debug, Clone)]
pub struct Caller(pub Principal);

impl<S: Send + Sync> FromRequestParts<S> for Caller {
    type Rejection = AuthError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Self::Rejection> {
        parts
            .extensions
            .get::<Principal>()
            .cloned()
            .map(Caller)
            .ok_or(AuthError::NoCaller)
    }
}

/// Which scope each of a service's routes needs, by method and path (after the
/// `/site/TOKEN` prefix is removed).
pub type AccessTable = fn(&Method, &str) -> Access;

#[derive(Clone)]
struct AuthLayerState {
    auth: Option<Arc<Auth>>,
    table: AccessTable,
}

/// Wraps a service's `router`: takes the token from the header or the path prefix,
/// removes the prefix, checks the route's [`Access`] and gives handlers the [`Caller`].
/// With `auth` `None` every caller is [`Principal::local`].
pub fn require(router: Router, auth: Option<Arc<Auth>>, table: AccessTable) -> Router {
    let state = AuthLayerState { auth, table };
    // Outside the router (as a fallback service), so the rewritten path is what is routed.
    let service = tower::ServiceBuilder::new()
        .layer(axum::middleware::from_fn_with_state(state, check))
        .service(router);
    Router::new().fallback_service(service)
}

/// Splits `/site/TOKEN/rest` into the token and `/rest`.
fn split_prefix(path: &str) -> Option<(&str, &str)> {
    let rest = path.strip_prefix(SITE_PREFIX)?;
    let (token, tail) = match rest.find('/') {
        Some(i) => (&rest[..i], &rest[i..]),
        None => (rest, "/"),
    };
    Some((token, tail))
}

fn bearer(parts: &axum::http::HeaderMap) -> Option<&str> {
    let value = parts.get(header::AUTHORIZATION)?.to_str().ok()?;
    let (kind, token) = value.trim().split_once(' ')?;
    kind.eq_ignore_ascii_case("bearer").then(|| token.trim())
}

async fn check(
    axum::extract::State(state): axum::extract::State<AuthLayerState>,
    mut request: Request,
    next: Next,
) -> Response {
    let mut token = bearer(request.headers()).map(str::to_owned);
    let path = request.uri().path().to_owned();
    if let Some((from_path, rest)) = split_prefix(&path) {
        token = token.or_else(|| Some(from_path.to_owned()));
        let rewritten = match request.uri().query() {
            Some(query) => format!("{rest}?{query}"),
            None => rest.to_owned(),
        };
        match rewritten.parse::<Uri>() {
            Ok(uri) => *request.uri_mut() = uri,
            Err(_) => return AuthError::UnknownToken.into_response(),
        }
    }
    let access = if KIT_ROUTES.contains(&request.uri().path()) {
        Access::Public
    } else {
        (state.table)(request.method(), request.uri().path())
    };
    let principal = match (&state.auth, access) {
        (None, _) => Some(Principal::local()),
        (Some(auth), Access::Public) => token.as_deref().and_then(|t| auth.authenticate(t)),
        (Some(auth), Access::Needs(scope)) => {
            let Some(token) = token.as_deref() else {
                return AuthError::MissingToken(scope.as_str()).into_response();
            };
            let Some(principal) = auth.authenticate(token) else {
                return AuthError::UnknownToken.into_response();
            };
            if !principal.has(scope) {
                return AuthError::MissingScope {
                    actor: principal.actor.to_string(),
                    needed: scope.as_str(),
                }
                .into_response();
            }
            Some(principal)
        }
    };
    if let Some(principal) = principal {
        request.extensions_mut().insert(principal);
    }
    next.run(request).await
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::Body;
    use axum::routing::get;
    use tower::ServiceExt;

    const ROBOT: &str = "cair_robot-token-of-school-a-000000000000";
    const ADMIN: &str = "cair_admin-token-of-school-b-000000000000";

    fn file() -> String {
        format!(
            "[[site]]\nname = \"school-a\"\n[[site.token]]\nname = \"pepper\"\nsha256 = \"{}\"\nscopes = [\"robot\"]\n\
             [[site]]\nname = \"school-b\"\nmax_sessions = 3\n[[site.token]]\nname = \"office\"\nsha256 = \"{}\"\nscopes = [\"admin\", \"enrol\"]\n",
            hash_token(ROBOT),
            hash_token(ADMIN)
        )
    }

    #[test]
    fn tokens_resolve_to_their_site_and_scopes() {
        let auth = Auth::parse(&file(), "test").unwrap();
        let robot = auth.authenticate(ROBOT).unwrap();
        assert_eq!(&*robot.site, "school-a");
        assert_eq!(&*robot.actor, "school-a/pepper");
        assert!(robot.has(Scope::Robot) && !robot.has(Scope::Admin));
        let admin = auth.authenticate(ADMIN).unwrap();
        assert_eq!(&*admin.site, "school-b");
        assert!(admin.has(Scope::Admin) && admin.has(Scope::Enrol));
        assert!(
            auth.authenticate("cair_not-a-token-of-anyone-00000")
                .is_none()
        );
        assert!(auth.authenticate("").is_none());
        assert!(
            !format!("{robot:?} {auth:?}").contains(ROBOT),
            "Debug never shows a token"
        );
        assert_eq!(auth.site("school-b").unwrap().max_sessions, Some(3));
        // The file holds digests only.
        assert!(!file().contains(ROBOT));
    }

    #[test]
    fn bad_files_name_the_problem() {
        let cases = [
            ("", "no [[site]]"),
            ("[[site]]\nname = \"Bad Name\"\n", "site name"),
            (
                "[[site]]\nname = \"a\"\n[[site.token]]\nname = \"t\"\nsha256 = \"abc\"\nscopes = [\"robot\"]\n",
                "64 hex",
            ),
            (
                "[[site]]\nname = \"a\"\n[[site.token]]\nname = \"t\"\nsha256 = \"00\"\nscopes = [\"root\"]\n",
                "root",
            ),
            ("[[site]]\nname = \"a\"\n", "no token"),
            (
                &format!(
                    "[[site]]\nname = \"a\"\n[[site.token]]\nname = \"pepper\"\nsha256 = \"{}\"\nscopes = [\"robot\"]\n\
                     [[site.token]]\nname = \"pepper\"\nsha256 = \"{}\"\nscopes = [\"admin\"]\n",
                    hash_token(ROBOT),
                    hash_token(ADMIN)
                ),
                "two tokens are named \"pepper\"",
            ),
        ];
        for (text, needle) in cases {
            let err = Auth::parse(text, "sites.toml").unwrap_err().to_string();
            assert!(err.contains(needle) && err.contains("sites.toml"), "{err}");
        }
    }

    #[test]
    fn a_huge_or_binary_file_is_refused_unread() {
        let dir = tempfile::tempdir().unwrap();
        // A sparse 4 GiB file: read whole, it would take seconds and gigabytes.
        let huge = dir.path().join("huge.toml");
        std::fs::File::create(&huge)
            .unwrap()
            .set_len(4 << 30)
            .unwrap();
        let err = Auth::load(&huge).unwrap_err().to_string();
        assert!(err.contains("huge.toml") && err.contains("bytes"), "{err}");
        assert!(err.len() < 200, "{err}");
        let binary = dir.path().join("binary.toml");
        std::fs::write(&binary, b"[[site]]\nname = \"\xff\xfe\"\n").unwrap();
        let err = Auth::load(&binary).unwrap_err().to_string();
        assert!(
            err.contains("binary.toml") && err.contains("UTF-8"),
            "{err}"
        );
        let err = Auth::load(&dir.path().join("missing.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing.toml"), "{err}");
    }

    #[test]
    fn new_tokens_are_long_random_and_plausible() {
        let (a, b) = (new_token(), new_token());
        assert_ne!(a, b);
        assert_eq!(a.len(), 69);
        assert!(plausible_token(&a));
        assert_eq!(hash_token("abc").len(), 64);
    }

    fn table(_: &Method, path: &str) -> Access {
        match path {
            "/health" => Access::Public,
            "/admin" => Access::Needs(Scope::Admin),
            _ => Access::Needs(Scope::Robot),
        }
    }

    async fn call(app: &Router, uri: &str, token: Option<&str>) -> (StatusCode, String) {
        let mut request = Request::get(uri);
        if let Some(token) = token {
            request = request.header("authorization", format!("Bearer {token}"));
        }
        let response = app
            .clone()
            .oneshot(request.body(Body::empty()).unwrap())
            .await
            .unwrap();
        let status = response.status();
        let body = axum::body::to_bytes(response.into_body(), 1 << 16)
            .await
            .unwrap();
        (status, String::from_utf8_lossy(&body).into_owned())
    }

    #[tokio::test]
    async fn the_layer_checks_scopes_and_strips_the_prefix() {
        let auth = Arc::new(Auth::parse(&file(), "test").unwrap());
        let router = Router::new()
            .route("/health", get(|| async { "ok" }))
            .route(
                "/admin",
                get(|Caller(c): Caller| async move { c.site.to_string() }),
            )
            .route(
                "/turn",
                get(|Caller(c): Caller, uri: Uri| async move { format!("{} {uri}", c.site) }),
            );
        let app = require(router, Some(auth), table);
        assert_eq!(call(&app, "/health", None).await.0, StatusCode::OK);
        let (status, body) = call(&app, "/turn", None).await;
        assert_eq!(status, StatusCode::UNAUTHORIZED);
        assert!(body.contains("token_required"), "{body}");
        assert_eq!(
            call(&app, "/turn", Some("cair_wrong-token-0000000000000"))
                .await
                .0,
            StatusCode::UNAUTHORIZED
        );
        assert_eq!(
            call(&app, "/turn", Some(ROBOT)).await,
            (StatusCode::OK, "school-a /turn".to_owned())
        );
        let (status, body) = call(&app, "/admin", Some(ROBOT)).await;
        assert_eq!(status, StatusCode::FORBIDDEN);
        assert!(body.contains("scope_required"), "{body}");
        assert_eq!(
            call(&app, "/admin", Some(ADMIN)).await,
            (StatusCode::OK, "school-b".to_owned())
        );
        // The path form, with a query kept.
        assert_eq!(
            call(&app, &format!("/site/{ROBOT}/turn?x=1"), None).await,
            (StatusCode::OK, "school-a /turn?x=1".to_owned())
        );
        assert_eq!(
            call(&app, "/site/cair_wrong-token-0000000000000/turn", None)
                .await
                .0,
            StatusCode::UNAUTHORIZED
        );
        // Without an auth file everyone is the local site.
        let router = Router::new().route(
            "/admin",
            get(|Caller(c): Caller| async move { c.site.to_string() }),
        );
        let open = require(router, None, table);
        assert_eq!(
            call(&open, "/admin", None).await,
            (StatusCode::OK, "local".to_owned())
        );
    }
}
