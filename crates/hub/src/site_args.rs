//! The command-line flags of sites and session logs, shared by the `hub` binary and `cair serve`.

use std::time::Duration;

use crate::session_log::SiteLimits;

/// Sites, tokens and the session logs' retention and caps.
#[derive(Debug, Clone, clap::Args)]
pub struct SiteArgs {
    #[command(flatten)]
    pub auth: service_kit::auth::AuthArgs,
    /// Session logs (and robot client logs) older than this many days are deleted (checked
    /// hourly); kept when absent.
    #[arg(long, env = "CAIR_RETENTION_DAYS", value_parser = clap::value_parser!(u32).range(1..))]
    pub retention_days: Option<u32>,
    /// Session logs a site may keep (an auth file's site may set its own `max_sessions`).
    #[arg(long, env = "CAIR_MAX_SESSIONS_PER_SITE", default_value_t = 10_000)]
    pub max_sessions_per_site: u64,
    /// Bytes of session logs a site may keep (or the site's `max_log_bytes`).
    #[arg(long, env = "CAIR_MAX_LOG_BYTES_PER_SITE", default_value_t = 1 << 30)]
    pub max_log_bytes_per_site: u64,
}

impl SiteArgs {
    /// How long logs are kept; `None`: for ever.
    pub fn retention(&self) -> Option<Duration> {
        self.retention_days
            .map(|d| Duration::from_secs(u64::from(d) * 86_400))
    }

    /// The per-site caps.
    pub fn site_limits(&self) -> SiteLimits {
        SiteLimits {
            max_sessions: self.max_sessions_per_site,
            max_log_bytes: self.max_log_bytes_per_site,
        }
    }
}
