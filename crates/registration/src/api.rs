//! The HTTP handlers (see the crate docs for the table of calls).

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::Method;
use axum::http::StatusCode;
use axum::response::IntoResponse;
use serde::{Deserialize, Serialize};
use service_kit::auth::Refusals;
use service_kit::auth::{Access, Caller, Principal, Scope};
use service_kit::openapi::{Binary, OpenApiRouter, routes};
use service_kit::{ErrorBody, Json, JsonBodyRejections};
use speech::audio::{Audio, AudioError, load_wav};
use speech::identify::{EnrollmentRefused, SpeakerProfile};
use uuid::Uuid;

use crate::store::{AuditEntry, Gender, MetadataPatch, ProfileRecord, StoreOutcome, Who};
use crate::{AppState, GENERIC_SPEAKER, RegistrationError};

/// Longest accepted name, in characters.
pub const MAX_NAME_CHARS: usize = 100;
/// Highest accepted age.
pub const MAX_AGE: u32 = 150;
/// How often an enrollment retries after losing a race with another enrollment of the profile.
const ENROLL_ATTEMPTS: usize = 4;

/// `POST /profiles` body.
#[derive(Debug, Clone, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NewProfile {
    /// The speaker's name (1-100 characters, no control characters, no bidirectional embeddings,
    /// overrides or isolates).
    pub name: String,
    /// `"f"`, `"m"` or `"nb"`.
    pub gender: Gender,
    /// Age in years (0-150).
    #[serde(default)]
    pub age: Option<u32>,
}

/// `PATCH /profiles/{id}` body; absent fields are kept.
#[derive(Debug, Clone, Default, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ProfilePatch {
    /// New name.
    #[serde(default)]
    pub name: Option<String>,
    /// New gender.
    #[serde(default)]
    pub gender: Option<Gender>,
    /// New age.
    #[serde(default)]
    pub age: Option<u32>,
}

/// A profile as answered: metadata and enrollment status, never voice data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ProfileView {
    /// UUID v4.
    pub profile_id: Uuid,
    /// Name.
    pub name: String,
    /// Gender pronoun.
    pub gender: Gender,
    /// Age, when given.
    pub age: Option<u32>,
    /// Unix seconds.
    pub created_at: i64,
    /// Unix seconds.
    pub updated_at: i64,
    /// Enrollment progress.
    pub enrollment: EnrollmentView,
}

/// Where an enrollment stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct EnrollmentView {
    /// Seconds of speech held.
    pub speech_seconds: f64,
    /// Seconds still needed (0 when enough).
    pub remaining_seconds: f64,
    /// True when the enrollment is complete.
    pub enough: bool,
    /// Speech needed for a complete enrollment.
    pub required_seconds: f64,
}

/// `POST /profiles/{id}/enrollment` answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct EnrollmentAnswer {
    /// The profile.
    pub profile_id: Uuid,
    /// Seconds of audio received in this upload.
    pub received_seconds: f64,
    /// Speech this upload added (kept after silence trimming), in seconds.
    pub added_seconds: f64,
    /// Estimated signal-to-noise ratio of this upload, in dB (60 for a silent background).
    pub estimated_snr_db: f64,
    /// Speech held in total.
    pub speech_seconds: f64,
    /// Seconds still needed.
    pub remaining_seconds: f64,
    /// True when enough speech is enrolled.
    pub enough: bool,
    /// What to do next, for the person enrolling ("record about N s more speech" or complete).
    pub message: String,
}

/// One candidate of an identification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct RankedProfile {
    /// The candidate.
    pub profile_id: String,
    /// Cosine similarity.
    pub score: f32,
}

/// `POST /identify` answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct IdentifyAnswer {
    /// The speaker, or the generic id below the threshold (or when nobody is enrolled).
    pub profile_id: String,
    /// 0..1, 0.3 at the threshold (see the crate docs).
    pub confidence: f64,
    /// The best cosine score (0 when there is no candidate).
    pub score: f32,
    /// The threshold applied to `score`.
    pub threshold: f32,
    /// Seconds of speech the decision rests on.
    pub speech_seconds: f64,
    /// Estimated SNR of the audio in dB (the threshold depends on it).
    pub estimated_snr_db: f64,
    /// Every enrolled profile, best first.
    pub ranking: Vec<RankedProfile>,
}

/// `GET /profiles` answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ProfileList {
    /// The caller's site's profiles, oldest first.
    pub profiles: Vec<ProfileView>,
}

/// `DELETE /profiles` and `DELETE /profiles/{id}` answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Deleted {
    /// How many profiles were deleted (their voice data erased).
    pub deleted: usize,
}

/// `GET /audit` answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct AuditLog {
    /// Oldest first.
    pub audit: Vec<AuditEntry>,
}

/// The routes of the API.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create, list, delete_all))
        .routes(routes!(get_one, patch, delete_one))
        .routes(routes!(enroll))
        .routes(routes!(identify))
        .routes(routes!(audit_log))
}

/// Which scope each route needs (`service_kit::auth`): identification is the robot's;
/// creating, reading one, changing and enrolling a profile need `enrol`; listing,
/// deleting and the audit log need `admin`. Anything not named needs `admin`.
pub fn access(method: &Method, path: &str) -> Access {
    let segments: Vec<&str> = path.trim_matches('/').split('/').collect();
    match (method, segments.as_slice()) {
        (&Method::POST, ["identify"]) => Access::Needs(Scope::Robot),
        (&Method::POST, ["profiles"]) => Access::Needs(Scope::Enrol),
        (&Method::GET | &Method::PATCH, ["profiles", _]) => Access::Needs(Scope::Enrol),
        (&Method::POST, ["profiles", _, "enrollment"]) => Access::Needs(Scope::Enrol),
        _ => Access::Needs(Scope::Admin),
    }
}

fn who(caller: &Principal) -> Who<'_> {
    Who {
        site: &caller.site,
        actor: &caller.actor,
    }
}

/// Maps the best score to the confidence scale on which the threshold is 0.3.
pub fn confidence(score: f32, threshold: f32) -> f64 {
    let (s, t) = (
        f64::from(score),
        f64::from(threshold).clamp(1e-6, 1.0 - 1e-6),
    );
    let c = if s < t {
        0.3 * s / t
    } else {
        0.3 + 0.7 * (s - t) / (1.0 - t)
    };
    c.clamp(0.0, 1.0)
}

async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, RegistrationError> + Send + 'static,
) -> Result<T, RegistrationError> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| RegistrationError::Task(e.to_string()))?
}

fn parse_id(raw: &str) -> Result<Uuid, RegistrationError> {
    Uuid::parse_str(raw).map_err(|_| RegistrationError::BadProfileId(raw.to_owned()))
}

fn body_bytes(body: Result<Bytes, BytesRejection>) -> Result<Bytes, RegistrationError> {
    body.map_err(|r| RegistrationError::Body {
        status: r.status(),
        detail: r.body_text(),
    })
}

/// Decodes an uploaded WAV, naming what is wrong with it.
pub fn decode_audio(bytes: &[u8]) -> Result<Audio, RegistrationError> {
    if bytes.is_empty() {
        return Err(AudioError::NotWav("the body is empty".into()).into());
    }
    Ok(load_wav(bytes)?)
}

fn valid_name(name: &str) -> Result<String, RegistrationError> {
    let name = name.trim();
    if name.is_empty() {
        return Err(RegistrationError::InvalidField(
            "name must not be empty".into(),
        ));
    }
    if name.chars().count() > MAX_NAME_CHARS {
        return Err(RegistrationError::InvalidField(format!(
            "name is longer than {MAX_NAME_CHARS} characters"
        )));
    }
    if name.chars().any(char::is_control) {
        return Err(RegistrationError::InvalidField(
            "name must not contain control characters".into(),
        ));
    }
    // Embeddings, overrides and isolates reorder the text around them where a name is shown (the
    // dashboard, the audit log): a name could pass for another. Right-to-left names need none.
    if let Some(c) = name
        .chars()
        .find(|c| matches!(c, '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}'))
    {
        return Err(RegistrationError::InvalidField(format!(
            "name must not contain the bidirectional control character U+{:04X}",
            u32::from(c)
        )));
    }
    Ok(name.to_owned())
}

fn valid_age(age: Option<u32>) -> Result<Option<u32>, RegistrationError> {
    match age {
        Some(a) if a > MAX_AGE => Err(RegistrationError::InvalidField(format!(
            "age {a} is above {MAX_AGE}"
        ))),
        other => Ok(other),
    }
}

fn view(state: &AppState, r: ProfileRecord) -> ProfileView {
    let required = state.identifier.config().enough_speech_seconds;
    ProfileView {
        profile_id: r.profile_id,
        name: r.name,
        gender: r.gender,
        age: r.age,
        created_at: r.created_at,
        updated_at: r.updated_at,
        enrollment: EnrollmentView {
            speech_seconds: r.speech_seconds,
            remaining_seconds: (required - r.speech_seconds).max(0.0),
            enough: r.speech_seconds >= required,
            required_seconds: required,
        },
    }
}

/// Creates a profile (metadata only; the voice comes by enrollment). Scope `enrol`.
#[utoipa::path(post, path = "/profiles", tag = "profiles",
    request_body = NewProfile,
    responses(
        (status = 201, description = "The new profile", body = ProfileView),
        (status = 422, description = "`invalid_request` (name, age), `invalid_json_fields`", body = ErrorBody),
        JsonBodyRejections, Refusals))]
async fn create(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Json(body): Json<NewProfile>,
) -> Result<impl IntoResponse, RegistrationError> {
    let name = valid_name(&body.name)?;
    let age = valid_age(body.age)?;
    let store = state.store.clone();
    let record = blocking(move || Ok(store.create(who(&caller), &name, body.gender, age)?)).await?;
    tracing::debug!(profile_id = %record.profile_id, "profile created");
    Ok((StatusCode::CREATED, Json(view(&state, record))))
}

/// The caller's site's profiles. Scope `admin`.
#[utoipa::path(get, path = "/profiles", tag = "profiles",
    responses((status = 200, description = "Every profile of the site", body = ProfileList), Refusals))]
async fn list(
    State(state): State<AppState>,
    Caller(caller): Caller,
) -> Result<impl IntoResponse, RegistrationError> {
    let store = state.store.clone();
    let records = blocking(move || Ok(store.list(&caller.site)?)).await?;
    let profiles: Vec<ProfileView> = records.into_iter().map(|r| view(&state, r)).collect();
    Ok(Json(ProfileList { profiles }))
}

/// One profile and its enrollment progress. Scope `enrol`.
#[utoipa::path(get, path = "/profiles/{id}", tag = "profiles", params(("id" = String, Path, description = "The profile id (a UUID)")),
    responses(
        (status = 200, description = "The profile", body = ProfileView),
        (status = 404, description = "`unknown_profile`", body = ErrorBody),
        (status = 422, description = "`bad_profile_id`: not a UUID", body = ErrorBody),
        Refusals))]
async fn get_one(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Path(id): Path<String>,
) -> Result<Json<ProfileView>, RegistrationError> {
    let uuid = parse_id(&id)?;
    let store = state.store.clone();
    let record = blocking(move || Ok(store.get(&caller.site, uuid)?))
        .await?
        .ok_or(RegistrationError::UnknownProfile(id))?;
    Ok(Json(view(&state, record)))
}

/// Changes a profile's name, gender or age; absent fields are kept. Scope `enrol`.
#[utoipa::path(patch, path = "/profiles/{id}", tag = "profiles", params(("id" = String, Path, description = "The profile id (a UUID)")),
    request_body = ProfilePatch,
    responses(
        (status = 200, description = "The changed profile", body = ProfileView),
        (status = 404, description = "`unknown_profile`", body = ErrorBody),
        (status = 422, description = "`bad_profile_id`, `invalid_request`, `invalid_json_fields`", body = ErrorBody),
        JsonBodyRejections, Refusals))]
async fn patch(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Path(id): Path<String>,
    Json(body): Json<ProfilePatch>,
) -> Result<Json<ProfileView>, RegistrationError> {
    let uuid = parse_id(&id)?;
    let patch = MetadataPatch {
        name: body.name.as_deref().map(valid_name).transpose()?,
        gender: body.gender,
        age: body.age.map(|a| valid_age(Some(a))).transpose()?,
    };
    let store = state.store.clone();
    let record = blocking(move || Ok(store.update_metadata(who(&caller), uuid, &patch)?))
        .await?
        .ok_or(RegistrationError::UnknownProfile(id))?;
    Ok(Json(view(&state, record)))
}

/// Deletes a profile and erases its voice data. Scope `admin`.
#[utoipa::path(delete, path = "/profiles/{id}", tag = "profiles", params(("id" = String, Path, description = "The profile id (a UUID)")),
    responses(
        (status = 200, description = "`{\"deleted\": 1}`", body = Deleted),
        (status = 404, description = "`unknown_profile`", body = ErrorBody),
        (status = 422, description = "`bad_profile_id`", body = ErrorBody),
        Refusals))]
async fn delete_one(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Path(id): Path<String>,
) -> Result<impl IntoResponse, RegistrationError> {
    let uuid = parse_id(&id)?;
    let store = state.store.clone();
    if !blocking(move || Ok(store.delete(who(&caller), uuid)?)).await? {
        return Err(RegistrationError::UnknownProfile(id));
    }
    tracing::debug!(profile_id = %uuid, "profile deleted");
    Ok(Json(Deleted { deleted: 1 }))
}

/// Deletes every profile of the caller's site and erases their voice data. Scope `admin`.
#[utoipa::path(delete, path = "/profiles", tag = "profiles",
    responses((status = 200, description = "How many were deleted", body = Deleted), Refusals))]
async fn delete_all(
    State(state): State<AppState>,
    Caller(caller): Caller,
) -> Result<impl IntoResponse, RegistrationError> {
    let store = state.store.clone();
    let n = blocking(move || Ok(store.delete_all(who(&caller))?)).await?;
    tracing::info!(deleted = n, "all profiles deleted");
    Ok(Json(Deleted { deleted: n }))
}

/// Adds a recording to a profile's voice. Too little speech or too much noise is refused
/// (nothing stored), with what to do. Scope `enrol`.
#[utoipa::path(post, path = "/profiles/{id}/enrollment", tag = "profiles", params(("id" = String, Path, description = "The profile id (a UUID)")),
    request_body(content = inline(Binary), content_type = "audio/wav", description = "A WAV recording (PCM or float, any rate, mono or stereo)"),
    responses(
        (status = 200, description = "Speech kept, estimated SNR, what is still needed", body = EnrollmentAnswer),
        (status = 404, description = "`unknown_profile`", body = ErrorBody),
        (status = 409, description = "`busy`: other enrollments of the profile kept winning; retry", body = ErrorBody),
        (status = 413, description = "`body_too_large`", body = ErrorBody),
        (status = 422, description = "`bad_profile_id`, `not_wav` and the other WAV errors, `no_speech`, `too_little_speech`, `too_noisy`", body = ErrorBody),
        Refusals))]
async fn enroll(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Path(id): Path<String>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<EnrollmentAnswer>, RegistrationError> {
    let uuid = parse_id(&id)?;
    let bytes = body_bytes(body)?;
    let store = state.store.clone();
    let identifier = state.identifier.clone();
    blocking(move || {
        // Check the profile before the (slow) embedding, so an unknown id answers 404 at once.
        if store.get(&caller.site, uuid)?.is_none() {
            return Err(RegistrationError::UnknownProfile(id));
        }
        let audio = decode_audio(&bytes)?;
        // The embedding of the new audio does not depend on the stored profile: compute it once
        // into an empty profile, then add it to whatever is stored (retrying on a race). Too little
        // speech or too much noise is refused before anything is stored.
        let mut added = SpeakerProfile::default();
        let (_, report) = match identifier.enroll_checked(&mut added, &audio) {
            Ok(done) => done,
            Err(EnrollmentRefused::TooLittleSpeech {
                speech_seconds: 0.0,
                ..
            }) => {
                return Err(RegistrationError::NoSpeech {
                    seconds: audio.duration_seconds(),
                });
            }
            Err(refused) => return Err(RegistrationError::Refused(refused)),
        };
        for _ in 0..ENROLL_ATTEMPTS {
            let Some((mut profile, version)) = store.voice(&caller.site, uuid)? else {
                return Err(RegistrationError::UnknownProfile(id));
            };
            profile.add(&added);
            match store.store_voice(who(&caller), uuid, version, &profile)? {
                StoreOutcome::Stored => {
                    let status = identifier.status(&profile);
                    tracing::debug!(profile_id = %uuid, seconds = status.speech_seconds, "enrolled");
                    let message = if status.enough {
                        "enrollment complete".to_owned()
                    } else {
                        format!(
                            "not enough speech yet: record about {:.0} s more",
                            status.remaining_seconds.ceil()
                        )
                    };
                    return Ok(Json(EnrollmentAnswer {
                        profile_id: uuid,
                        received_seconds: report.input_seconds,
                        added_seconds: added.speech_seconds,
                        estimated_snr_db: report.snr_db,
                        speech_seconds: status.speech_seconds,
                        remaining_seconds: status.remaining_seconds,
                        enough: status.enough,
                        message,
                    }));
                }
                StoreOutcome::Missing => return Err(RegistrationError::UnknownProfile(id)),
                StoreOutcome::Conflict => continue,
            }
        }
        Err(RegistrationError::Busy(id))
    })
    .await
}

/// `GET /audit?profile_id=&limit=` query.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct AuditQuery {
    /// Only this profile's rows.
    #[serde(default)]
    pub profile_id: Option<String>,
    /// The latest rows at most (default and maximum 1000).
    #[serde(default)]
    pub limit: Option<usize>,
}

/// `GET /audit`: the caller's site's audit log (who changed which profile, when; no values).
#[utoipa::path(get, path = "/audit", tag = "profiles", params(AuditQuery),
    responses(
        (status = 200, description = "The site's audit rows, oldest first", body = AuditLog),
        (status = 422, description = "`invalid_request` (query), `bad_profile_id`", body = ErrorBody),
        Refusals))]
async fn audit_log(
    State(state): State<AppState>,
    Caller(caller): Caller,
    query: Result<axum::extract::Query<AuditQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<impl IntoResponse, RegistrationError> {
    let axum::extract::Query(query) =
        query.map_err(|r| RegistrationError::InvalidField(r.body_text()))?;
    let profile = query.profile_id.as_deref().map(parse_id).transpose()?;
    let limit = query.limit.unwrap_or(1000).clamp(1, 1000);
    let store = state.store.clone();
    let entries = blocking(move || Ok(store.audit_log(&caller.site, profile, limit)?)).await?;
    Ok(Json(AuditLog { audit: entries }))
}

/// Who is speaking in a recording, among the caller's site's profiles. Scope `robot`.
#[utoipa::path(post, path = "/identify", tag = "identification",
    request_body(content = inline(Binary), content_type = "audio/wav", description = "A WAV recording of one speaker"),
    responses(
        (status = 200, description = "The speaker (the generic id below the threshold), the score and the ranking", body = IdentifyAnswer),
        (status = 413, description = "`body_too_large`", body = ErrorBody),
        (status = 422, description = "`not_wav` and the other WAV errors", body = ErrorBody),
        Refusals))]
async fn identify(
    State(state): State<AppState>,
    Caller(caller): Caller,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<IdentifyAnswer>, RegistrationError> {
    let bytes = body_bytes(body)?;
    let store = state.store.clone();
    let identifier = state.identifier.clone();
    blocking(move || {
        let audio = decode_audio(&bytes)?;
        // Only the caller's site's voices: a robot of one site never names another's people.
        let candidates = store.voices(&caller.site)?;
        if candidates.is_empty() {
            // Nobody to compare with: skip the embedding.
            return Ok(Json(IdentifyAnswer {
                profile_id: GENERIC_SPEAKER.to_owned(),
                confidence: 0.0,
                score: 0.0,
                threshold: identifier.config().threshold,
                speech_seconds: 0.0,
                estimated_snr_db: 0.0,
                ranking: Vec::new(),
            }));
        }
        let query = identifier.query(&audio);
        let result = identifier.identify_query(&query, candidates.iter().map(|(id, p)| (*id, p)));
        let score = result.ranking.first().map_or(0.0, |s| s.score);
        let (profile_id, confidence) = match result.speaker {
            Some(id) => (id.to_string(), confidence(score, result.threshold)),
            None => (
                GENERIC_SPEAKER.to_owned(),
                if result.ranking.is_empty() {
                    0.0
                } else {
                    confidence(score, result.threshold).min(0.3)
                },
            ),
        };
        Ok(Json(IdentifyAnswer {
            profile_id,
            confidence,
            score,
            threshold: result.threshold,
            speech_seconds: result.speech_seconds,
            estimated_snr_db: query.snr_db,
            ranking: result
                .ranking
                .into_iter()
                .map(|s| RankedProfile {
                    profile_id: s.speaker.to_string(),
                    score: s.score,
                })
                .collect(),
        }))
    })
    .await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confidence_puts_the_threshold_at_0_3() {
        assert!((confidence(0.75, 0.75) - 0.3).abs() < 1e-9);
        assert!(confidence(0.74, 0.75) < 0.3);
        assert!(confidence(0.76, 0.75) > 0.3);
        assert_eq!(confidence(1.0, 0.75), 1.0);
        assert_eq!(confidence(-0.5, 0.75), 0.0);
        assert!(confidence(0.9, 0.75) > confidence(0.8, 0.75));
    }

    #[test]
    fn names_and_ages_are_validated() {
        assert_eq!(valid_name("  Ada ").unwrap(), "Ada");
        assert!(valid_name("   ").is_err());
        assert!(valid_name("a\nb").is_err());
        assert!(valid_name("ada\u{202E}nhoj").is_err());
        assert!(valid_name("\u{2067}ada").is_err());
        assert_eq!(valid_name("עדה").unwrap(), "עדה");
        assert!(valid_name(&"x".repeat(101)).is_err());
        assert!(valid_age(Some(151)).is_err());
        assert_eq!(valid_age(Some(30)).unwrap(), Some(30));
    }

    #[test]
    fn adding_profiles_sums_exactly() {
        let mut a = SpeakerProfile::default();
        let b = SpeakerProfile {
            speech_seconds: 2.0,
            partial_count: 1,
            partial_sum: vec![1.0; 4],
            short_count: 2,
            short_sum: vec![0.5; 4],
            augmented_sums: vec![vec![0.25; 4]],
            legacy: false,
        };
        a.add(&b);
        a.add(&b);
        assert_eq!(a.speech_seconds, 4.0);
        assert_eq!((a.partial_count, a.short_count), (2, 4));
        assert_eq!(a.partial_sum, vec![2.0; 4]);
        assert_eq!(a.short_sum, vec![1.0; 4]);
        assert_eq!(a.augmented_sums, vec![vec![0.5; 4]]);
    }
}
