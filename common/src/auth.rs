//! Optional shared-secret authentication of the gRPC API: a bearer token in the `authorization`
//! metadata of every call (`authorization: Bearer <token>`).
//!
//! The learner and `actor serve-env` require it when started with `WINDFARM_TOKEN` set; actors (and
//! local actors, which inherit the learner's environment) and the `windfarm_gym` Python package
//! send it when their `WINDFARM_TOKEN` is set. Off by default,
//! which suits loopback; on a cluster set it together with TLS ([`crate::tls`]). A call without
//! the right token is answered `UNAUTHENTICATED`.

use tonic::metadata::{Ascii, MetadataValue};
use tonic::service::Interceptor;
use tonic::{Request, Status};

/// The environment variable holding the shared token.
pub const TOKEN_ENV: &str = "WINDFARM_TOKEN";

/// The token from [`TOKEN_ENV`], if set and not empty.
pub fn token_from_env() -> Option<String> {
    std::env::var(TOKEN_ENV).ok().filter(|t| !t.is_empty())
}

/// A token that cannot travel in gRPC metadata.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{} must be printable ASCII", TOKEN_ENV)]
pub struct InvalidToken;

fn bearer(token: &str) -> Result<MetadataValue<Ascii>, InvalidToken> {
    format!("Bearer {token}").parse().map_err(|_| InvalidToken)
}

/// Client side: adds the token to every outgoing call (nothing when there is none).
#[derive(Debug, Clone, Default)]
pub struct BearerToken {
    header: Option<MetadataValue<Ascii>>,
}

impl BearerToken {
    /// Sends `token`, or nothing for `None`.
    pub fn new(token: Option<&str>) -> Result<Self, InvalidToken> {
        Ok(Self {
            header: token.map(bearer).transpose()?,
        })
    }

    /// The token of [`TOKEN_ENV`].
    pub fn from_env() -> Result<Self, InvalidToken> {
        Self::new(token_from_env().as_deref())
    }
}

impl Interceptor for BearerToken {
    fn call(&mut self, mut request: Request<()>) -> Result<Request<()>, Status> {
        if let Some(header) = &self.header {
            request
                .metadata_mut()
                .insert("authorization", header.clone());
        }
        Ok(request)
    }
}

/// Server side: refuses calls without the expected token (lets everything through when none is
/// expected).
#[derive(Debug, Clone, Default)]
pub struct RequireToken {
    expected: Option<MetadataValue<Ascii>>,
}

impl RequireToken {
    /// Requires `token`, or nothing for `None`.
    pub fn new(token: Option<&str>) -> Result<Self, InvalidToken> {
        Ok(Self {
            expected: token.map(bearer).transpose()?,
        })
    }

    /// Requires the token of [`TOKEN_ENV`], if set.
    pub fn from_env() -> Result<Self, InvalidToken> {
        Self::new(token_from_env().as_deref())
    }

    /// Whether a token is required.
    pub fn is_enabled(&self) -> bool {
        self.expected.is_some()
    }
}

impl Interceptor for RequireToken {
    fn call(&mut self, request: Request<()>) -> Result<Request<()>, Status> {
        let Some(expected) = &self.expected else {
            return Ok(request);
        };
        match request.metadata().get("authorization") {
            Some(got) if constant_time_eq(got.as_bytes(), expected.as_bytes()) => Ok(request),
            Some(_) => Err(Status::unauthenticated("wrong bearer token")),
            None => Err(Status::unauthenticated(format!(
                "this service requires a bearer token (set {TOKEN_ENV})"
            ))),
        }
    }
}

/// Byte comparison whose time does not depend on where the first difference is.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn call_with(client: &mut BearerToken, server: &mut RequireToken) -> Result<(), Status> {
        let request = client.call(Request::new(()))?;
        server.call(request).map(drop)
    }

    #[test]
    fn the_right_token_passes_and_others_are_refused() {
        let mut server = RequireToken::new(Some("s3cret")).unwrap();
        assert!(call_with(&mut BearerToken::new(Some("s3cret")).unwrap(), &mut server).is_ok());
        let wrong = call_with(&mut BearerToken::new(Some("guess")).unwrap(), &mut server);
        assert_eq!(wrong.unwrap_err().code(), tonic::Code::Unauthenticated);
        let missing = call_with(&mut BearerToken::default(), &mut server).unwrap_err();
        assert_eq!(missing.code(), tonic::Code::Unauthenticated);
        assert!(missing.message().contains(TOKEN_ENV));
    }

    #[test]
    fn without_a_required_token_everything_passes() {
        let mut open = RequireToken::default();
        assert!(!open.is_enabled());
        assert!(call_with(&mut BearerToken::new(Some("any")).unwrap(), &mut open).is_ok());
        assert!(call_with(&mut BearerToken::default(), &mut open).is_ok());
    }

    #[test]
    fn a_token_must_be_printable_ascii() {
        assert!(RequireToken::new(Some("line\nbreak")).is_err());
    }
}
