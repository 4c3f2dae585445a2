//! TLS on the gRPC API (rustls, through tonic): the learner serves with a certificate and its key
//! (`learner train --tls-cert FILE --tls-key FILE`), clients trust the CA that signed it
//! (`actor work --tls-ca FILE`, `$WINDFARM_TLS_CA`).
//!
//! A TLS learner refuses plaintext clients (their bytes are not a TLS handshake), and a client
//! refuses a learner whose certificate its CA did not sign. Together with the bearer token of
//! [`crate::auth`] this is the set-up for a cluster: TLS keeps the token and the traffic private,
//! the token decides who may call.

use std::error::Error;
use std::path::{Path, PathBuf};

use tonic::transport::{Certificate, ClientTlsConfig, Identity, ServerTlsConfig};

/// The environment variable naming the CA file clients trust (same as `--tls-ca`).
pub const TLS_CA_ENV: &str = "WINDFARM_TLS_CA";

/// Why a TLS set-up could not be built.
#[derive(Debug, thiserror::Error)]
pub enum TlsError {
    /// A PEM file could not be read.
    #[error("cannot read the TLS {what} {}: {source}", path.display())]
    Read {
        /// What the file should hold (certificate, key, CA).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A PEM file holds nothing that looks like PEM.
    #[error("the TLS {what} {} is not a PEM file", path.display())]
    NotPem {
        /// What the file should hold.
        what: &'static str,
        /// The file.
        path: PathBuf,
    },
    /// An `https://` address without a CA to check the learner's certificate with.
    #[error("{url} is an https address: pass --tls-ca FILE (or set {TLS_CA_ENV}) with the CA that signed the learner's certificate")]
    HttpsWithoutCa {
        /// The address.
        url: String,
    },
}

fn read_pem(what: &'static str, path: &Path) -> Result<Vec<u8>, TlsError> {
    let bytes = std::fs::read(path).map_err(|source| TlsError::Read {
        what,
        path: path.to_path_buf(),
        source,
    })?;
    if !String::from_utf8_lossy(&bytes).contains("-----BEGIN ") {
        return Err(TlsError::NotPem {
            what,
            path: path.to_path_buf(),
        });
    }
    Ok(bytes)
}

/// The server side: the certificate chain in `cert` and its private key in `key` (both PEM).
pub fn server_config(cert: &Path, key: &Path) -> Result<ServerTlsConfig, TlsError> {
    let identity = Identity::from_pem(
        read_pem("certificate", cert)?,
        read_pem("private key", key)?,
    );
    Ok(ServerTlsConfig::new().identity(identity))
}

/// The client side: trust only the CA certificate(s) in `ca` (PEM). The name checked against the
/// learner's certificate is the address's host (a DNS name or an IP address).
pub fn client_config(ca: &Path) -> Result<ClientTlsConfig, TlsError> {
    let ca = Certificate::from_pem(read_pem("CA certificate", ca)?);
    Ok(ClientTlsConfig::new().ca_certificate(ca))
}

/// The address a client dials: with TLS, `http://` becomes `https://` (tonic speaks TLS only to
/// `https://` addresses); without, an `https://` address is an error that says what is missing.
pub fn endpoint_url(url: &str, tls: bool) -> Result<String, TlsError> {
    match (tls, url.strip_prefix("http://")) {
        (true, Some(rest)) => Ok(format!("https://{rest}")),
        (false, _) if url.starts_with("https://") => Err(TlsError::HttpsWithoutCa {
            url: url.to_string(),
        }),
        _ => Ok(url.to_string()),
    }
}

/// The rustls error somewhere in `error`'s chain of sources, if the failure was a TLS handshake
/// that cannot succeed on a retry (a certificate the CA did not sign, a name it does not cover).
pub fn handshake_failure<'e>(error: &'e (dyn Error + 'static)) -> Option<&'e rustls::Error> {
    let mut current = Some(error);
    while let Some(e) = current {
        if let Some(tls) = e.downcast_ref::<rustls::Error>() {
            return Some(tls);
        }
        if let Some(io) = e.downcast_ref::<std::io::Error>() {
            if let Some(tls) = io.get_ref().and_then(|i| i.downcast_ref::<rustls::Error>()) {
                return Some(tls);
            }
        }
        current = e.source();
    }
    None
}

/// `error` and each of its sources, joined by ": " (tonic's transport errors say only "transport
/// error" at the top; the cause is further down).
pub fn error_chain(error: &(dyn Error + 'static)) -> String {
    let mut text = error.to_string();
    let mut current = error.source();
    while let Some(e) = current {
        let part = e.to_string();
        if !text.ends_with(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
        current = e.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tls_turns_http_into_https_and_https_needs_a_ca() {
        assert_eq!(
            endpoint_url("http://learner:50051", true).unwrap(),
            "https://learner:50051"
        );
        assert_eq!(
            endpoint_url("https://learner:50051", true).unwrap(),
            "https://learner:50051"
        );
        assert_eq!(
            endpoint_url("http://learner:50051", false).unwrap(),
            "http://learner:50051"
        );
        let error = endpoint_url("https://learner:50051", false).unwrap_err();
        assert!(error.to_string().contains("--tls-ca"), "{error}");
    }

    #[test]
    fn a_missing_or_non_pem_file_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("ca.pem");
        let error = client_config(&missing).unwrap_err().to_string();
        assert!(error.contains("ca.pem"), "{error}");
        let junk = dir.path().join("junk.pem");
        std::fs::write(&junk, "not a certificate").unwrap();
        let error = client_config(&junk).unwrap_err().to_string();
        assert!(error.contains("not a PEM file"), "{error}");
    }

    #[test]
    fn a_rustls_error_is_found_below_io_errors() {
        let tls = rustls::Error::InvalidCertificate(rustls::CertificateError::UnknownIssuer);
        let io = std::io::Error::new(std::io::ErrorKind::InvalidData, tls);
        assert!(handshake_failure(&io).is_some());
        let other = std::io::Error::new(std::io::ErrorKind::ConnectionRefused, "refused");
        assert!(handshake_failure(&other).is_none());
    }
}
