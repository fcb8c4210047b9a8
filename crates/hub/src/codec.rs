//! The compatible API's bodies: zlib-compressed JSON (what Python's `zlib.compress`
//! writes), or plain JSON when the request says `Content-Type: application/json`.

use std::io::Read;

use axum::http::HeaderMap;
use flate2::read::ZlibDecoder;
use serde::de::DeserializeOwned;

use crate::HubError;

/// Whether the request declares a plain JSON body.
pub fn is_plain_json(headers: &HeaderMap) -> bool {
    headers
        .get(axum::http::header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.trim_start().starts_with("application/json"))
}

/// Inflates a zlib body, refusing more than `limit` bytes of output (a small compressed
/// body can expand enormously).
pub fn inflate(body: &[u8], limit: usize) -> Result<Vec<u8>, HubError> {
    let mut out = Vec::new();
    let mut decoder = ZlibDecoder::new(body).take(limit as u64 + 1);
    decoder
        .read_to_end(&mut out)
        .map_err(|e| HubError::NotZlib(e.to_string()))?;
    if out.len() > limit {
        return Err(HubError::BodyTooLarge { limit });
    }
    Ok(out)
}

/// Decodes a compatible-API body into `T`, naming what is wrong when it cannot.
pub fn decode<T: DeserializeOwned>(
    headers: &HeaderMap,
    body: &[u8],
    inflated_limit: usize,
) -> Result<T, HubError> {
    let json = if is_plain_json(headers) {
        body.to_vec()
    } else {
        inflate(body, inflated_limit)?
    };
    let value: serde_json::Value =
        serde_json::from_slice(&json).map_err(|e| HubError::BadJson(e.to_string()))?;
    serde_json::from_value(value).map_err(|e| HubError::MissingOrInvalidField(e.to_string()))
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use flate2::Compression;
    use flate2::write::ZlibEncoder;

    use super::*;

    fn zlib(bytes: &[u8]) -> Vec<u8> {
        let mut encoder = ZlibEncoder::new(Vec::new(), Compression::default());
        encoder.write_all(bytes).unwrap();
        encoder.finish().unwrap()
    }

    #[test]
    fn inflates_zlib_and_refuses_bombs() {
        assert_eq!(inflate(&zlib(b"{\"a\":1}"), 100).unwrap(), b"{\"a\":1}");
        let bomb = zlib(&vec![b' '; 10_000]);
        assert!(matches!(
            inflate(&bomb, 1000),
            Err(HubError::BodyTooLarge { limit: 1000 })
        ));
        assert!(matches!(
            inflate(b"{\"a\":1}", 100),
            Err(HubError::NotZlib(_))
        ));
    }

    #[test]
    fn decode_names_the_problem() {
        let headers = HeaderMap::new();
        let err = decode::<serde_json::Value>(&headers, &zlib(b"not json"), 100).unwrap_err();
        assert!(matches!(err, HubError::BadJson(_)));
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct Needs {
            client_sentence: String,
        }
        let err = decode::<Needs>(&headers, &zlib(b"{}"), 100).unwrap_err();
        assert!(err.to_string().contains("client_sentence"), "{err}");
    }
}
