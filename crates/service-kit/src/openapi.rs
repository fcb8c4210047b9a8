//! OpenAPI documents generated from the code. Every service registers its routes through an
//! [`OpenApiRouter`] with [`routes!`]: a route and its description are one registration, so a
//! served route cannot be left out of the document. [`serve_document`] turns the router into
//! an axum router that also answers `GET /openapi.json`.
//!
//! Handlers carry `#[utoipa::path(...)]` (method, path, body, every status they answer) and
//! the JSON types derive `utoipa::ToSchema`.

use axum::body::Bytes;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::{Extension, Router};
use utoipa::openapi::{InfoBuilder, LicenseBuilder, OpenApi};
pub use utoipa_axum::router::OpenApiRouter;
pub use utoipa_axum::routes;

use crate::ErrorBody;

/// A binary request body in a document (a WAV recording, zlib bytes):
/// `request_body(content = inline(Binary), content_type = "audio/wav")`.
#[derive(utoipa::ToSchema)]
#[schema(value_type = String, format = Binary)]
pub struct Binary(pub Vec<u8>);

/// An empty router whose document already knows the shared [`ErrorBody`] schema.
pub fn router<S: Clone + Send + Sync + 'static>() -> OpenApiRouter<S> {
    let mut api = OpenApi::default();
    let components = api.components.get_or_insert_with(Default::default);
    components.schemas.insert(
        "ErrorBody".into(),
        <ErrorBody as utoipa::PartialSchema>::schema(),
    );
    OpenApiRouter::with_openapi(api)
}

/// `router`'s routes plus `GET /openapi.json`, which answers the document: its paths from
/// the handlers, its title and description given here, its version the crate's.
pub fn serve_document<S: Clone + Send + Sync + 'static>(
    router: OpenApiRouter<S>,
    title: &str,
    description: &str,
) -> Router<S> {
    let (router, mut api) = router.routes(routes!(document)).split_for_parts();
    api.info = InfoBuilder::new()
        .title(title)
        .version(env!("CARGO_PKG_VERSION"))
        .description(Some(description))
        .license(Some(
            LicenseBuilder::new().name("MIT OR Apache-2.0").build(),
        ))
        .build();
    // Serialised once: the document does not change while the service runs.
    let body = match serde_json::to_vec(&api) {
        Ok(bytes) => Document(Bytes::from(bytes)),
        Err(error) => {
            tracing::error!(%error, "the OpenAPI document cannot be serialised");
            Document(Bytes::from_static(b"{}"))
        }
    };
    router.layer(Extension(body))
}

/// The serialised document.
#[derive(Clone)]
struct Document(Bytes);

/// This document.
#[utoipa::path(get, path = "/openapi.json", tag = "operations",
    responses((status = 200, description = "The OpenAPI 3.1 document of this service", content_type = "application/json")))]
async fn document(Extension(Document(body)): Extension<Document>) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], body).into_response()
}
