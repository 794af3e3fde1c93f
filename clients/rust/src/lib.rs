//! A client of the lowerbound protocol v1 (`spec/protocol.md`), over HTTP or a WebSocket.
//!
//! It knows the protocol, not the games: moves and observations are JSON values, so any
//! strategy (grid letters, line commands) can be driven through it.
//!
//! ```no_run
//! # async fn demo() -> Result<(), lowerbound_client::ClientError> {
//! use lowerbound_client::{Client, Outcome};
//! use serde_json::json;
//! let client = Client::new("http://127.0.0.1:8080");
//! let mut game = client
//!     .create(&json!({"adversary": "grid/map@1", "params": {"rows": ["S."]}}))
//!     .await?;
//! for step in ["E", "W"] {
//!     match game.send(json!(step)).await? {
//!         Outcome::Reply(reply) => println!("{}", reply["observation"]),
//!         Outcome::Illegal(problem) => println!("illegal: {}", problem["detail"]),
//!     }
//! }
//! println!("{}", game.result().await?["ratio"]);
//! # Ok(()) }
//! ```
#![forbid(unsafe_code)]

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use std::sync::{Arc, OnceLock};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

/// What can go wrong talking to a server.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The HTTP request failed or its answer was not JSON.
    #[error("HTTP: {}", with_causes(.0))]
    Http(#[from] reqwest::Error),
    /// The WebSocket failed.
    #[error("WebSocket: {0}")]
    WebSocket(#[from] tokio_tungstenite::tungstenite::Error),
    /// The server answered something the protocol does not allow.
    #[error("unexpected answer: {0}")]
    Protocol(String),
    /// The server refused the request with a problem document.
    #[error("{status} {code}: {detail}")]
    Problem {
        /// The HTTP status of the problem.
        status: u16,
        /// Its stable `code`.
        code: String,
        /// What was wrong.
        detail: String,
        /// The whole problem document.
        problem: Value,
    },
}

impl ClientError {
    fn from_problem(problem: Value) -> ClientError {
        ClientError::Problem {
            status: problem["status"].as_u64().unwrap_or(0) as u16,
            code: problem["code"].as_str().unwrap_or("").to_string(),
            detail: problem["detail"].as_str().unwrap_or("").to_string(),
            problem,
        }
    }

    /// The problem's `code`, if the server refused the request.
    pub fn code(&self) -> Option<&str> {
        match self {
            ClientError::Problem { code, .. } => Some(code),
            _ => None,
        }
    }
}

/// A server.
#[derive(Clone, Debug)]
pub struct Client {
    base: String,
    http: reqwest::Client,
}

/// The answer to a move request that the game accepted.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The moves were applied: the move reply (`seq`, `applied`, `status`, `observation`,
    /// `result` once ended).
    Reply(Value),
    /// An illegal move stopped the batch: the `illegal_move` problem (`applied`, `index`,
    /// `reason`, `seq`, `observation`). The game goes on from the applied prefix.
    Illegal(Value),
}

impl Outcome {
    /// The observation after the request.
    pub fn observation(&self) -> &Value {
        match self {
            Outcome::Reply(v) | Outcome::Illegal(v) => &v["observation"],
        }
    }
}

/// How often one request is sent again after a `429` or `503` with `Retry-After`.
const MAX_RETRIES: usize = 5;

/// The wait a `Retry-After: SECONDS` header asks for (at most 10 s).
fn retry_after(res: &reqwest::Response) -> Option<std::time::Duration> {
    let header = res.headers().get(reqwest::header::RETRY_AFTER)?;
    let seconds: u64 = header.to_str().ok()?.trim().parse().ok()?;
    Some(std::time::Duration::from_secs(seconds.min(10)))
}

/// `error` followed by its causes, `error: cause: cause`. A failed request's own message
/// names only its URL; why it failed (a refused connection, a certificate not trusted) is in
/// the causes. A cause whose message its parent already holds is left out.
pub fn with_causes(error: &(dyn std::error::Error + 'static)) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(c) = cause {
        let message = c.to_string();
        if !text.contains(&message) {
            text.push_str(": ");
            text.push_str(&message);
        }
        cause = c.source();
    }
    text
}

/// The TLS crypto provider of every client here (rustls over ring), installed as the
/// process's default the first time it is asked for, unless one was installed before; the
/// process's default is returned either way.
pub fn tls_provider() -> Arc<rustls::crypto::CryptoProvider> {
    static PROVIDER: std::sync::Once = std::sync::Once::new();
    PROVIDER.call_once(|| {
        // rustls deprecates ring's provider for its lack of post-quantum key exchange; its
        // classical suites (X25519, P-256, AES-GCM, ChaCha20) are sound, and the provider
        // rustls prefers, aws-lc-rs, is a C build several times larger on every profile.
        // `install_default` is refused only when a provider is installed already, which then
        // serves as well.
        #[allow(deprecated)]
        let _ = rustls::crypto::ring::default_provider().install_default();
    });
    rustls::crypto::CryptoProvider::get_default()
        .expect("a crypto provider is installed")
        .clone()
}

/// The TLS configuration of every `https://` and `wss://` connection made here, built once
/// per process: rustls with [`tls_provider`], certificates checked against the platform's
/// store (on Linux the system bundle, or the PEM file `SSL_CERT_FILE` names, read when this
/// is first called). On a machine without any CA certificate (a minimal container without
/// `ca-certificates`) every certificate is refused, saying why.
pub fn tls_config() -> Arc<rustls::ClientConfig> {
    static CONFIG: OnceLock<Arc<rustls::ClientConfig>> = OnceLock::new();
    CONFIG
        .get_or_init(|| {
            let provider = tls_provider();
            let verifier: Arc<dyn rustls::client::danger::ServerCertVerifier> =
                match rustls_platform_verifier::Verifier::new(provider.clone()) {
                    Ok(platform) => Arc::new(platform),
                    Err(_) => Arc::new(NoCertificateStore(provider.clone())),
                };
            let config = rustls::ClientConfig::builder_with_provider(provider)
                .with_safe_default_protocol_versions()
                .expect("the provider's default protocol versions")
                .dangerous()
                .with_custom_certificate_verifier(verifier)
                .with_no_client_auth();
            Arc::new(config)
        })
        .clone()
}

/// A `reqwest` client that speaks `https://` as well as `http://`, with [`tls_config`].
/// Every HTTP client of this crate and of the server is made here; a bare
/// `reqwest::Client::new()` would need a crypto provider installed first (see
/// [`tls_provider`]), since this build of reqwest has none of its own.
pub fn http_client() -> reqwest::Client {
    reqwest::Client::builder()
        .tls_backend_preconfigured((*tls_config()).clone())
        .build()
        .expect("an HTTP client with a preconfigured TLS backend")
}

/// The certificate verifier of a machine with no CA certificates: trusts no server.
#[derive(Debug)]
struct NoCertificateStore(Arc<rustls::crypto::CryptoProvider>);

impl rustls::client::danger::ServerCertVerifier for NoCertificateStore {
    fn verify_server_cert(
        &self,
        _: &rustls::pki_types::CertificateDer<'_>,
        _: &[rustls::pki_types::CertificateDer<'_>],
        _: &rustls::pki_types::ServerName<'_>,
        _: &[u8],
        _: rustls::pki_types::UnixTime,
    ) -> Result<rustls::client::danger::ServerCertVerified, rustls::Error> {
        Err(rustls::Error::General(
            "no CA certificates on this machine to check the server's certificate against \
             (install the system's CA bundle, e.g. Debian's ca-certificates, or set \
             SSL_CERT_FILE to a PEM file)"
                .into(),
        ))
    }

    fn verify_tls12_signature(
        &self,
        message: &[u8],
        cert: &rustls::pki_types::CertificateDer<'_>,
        dss: &rustls::DigitallySignedStruct,
    ) -> Result<rustls::client::danger::HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls12_signature(
            message,
            cert,
            dss,
            &self.0.signature_verification_algorithms,
        )
    }

    fn verify_tls13_signature(
        &self,
        message: &[u8],
        cert: &rustls::pki_types::CertificateDer<'_>,
        dss: &rustls::DigitallySignedStruct,
    ) -> Result<rustls::client::danger::HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls13_signature(
            message,
            cert,
            dss,
            &self.0.signature_verification_algorithms,
        )
    }

    fn supported_verify_schemes(&self) -> Vec<rustls::SignatureScheme> {
        self.0.signature_verification_algorithms.supported_schemes()
    }
}

impl Client {
    /// A client of the server at `base`, e.g. `http://127.0.0.1:8080` or
    /// `https://lowerbound.example.org` (see [`http_client`] for the certificates
    /// trusted).
    pub fn new(base: &str) -> Client {
        Client {
            base: base.trim_end_matches('/').to_string(),
            http: http_client(),
        }
    }

    /// The server's base URL.
    pub fn base(&self) -> &str {
        &self.base
    }

    /// Sends `req` and reads its JSON answer. A `429` (over a rate limit) or `503` (the store
    /// could not write) changed nothing on the server, so the same request is sent again after
    /// the `Retry-After` it names, a few times at most: the protocol makes that safe, since a
    /// move request carries its `seq`.
    async fn json(&self, req: reqwest::RequestBuilder) -> Result<(u16, Value), ClientError> {
        let mut req = req;
        for _ in 0..MAX_RETRIES {
            let Some(again) = req.try_clone() else { break };
            let res = req.send().await?;
            let status = res.status().as_u16();
            match (status, retry_after(&res)) {
                (429 | 503, Some(wait)) => {
                    tokio::time::sleep(wait).await;
                    req = again;
                }
                _ => return Ok((status, res.json().await?)),
            }
        }
        let res = req.send().await?;
        let status = res.status().as_u16();
        Ok((status, res.json().await?))
    }

    async fn get(&self, path: &str) -> Result<Value, ClientError> {
        let (status, body) = self
            .json(self.http.get(format!("{}{path}", self.base)))
            .await?;
        if status >= 300 {
            return Err(ClientError::from_problem(body));
        }
        Ok(body)
    }

    /// `GET /v1/games/{id}/picture.svg`: a picture of the game as it stands, as SVG text.
    pub async fn picture_svg(&self, id: &str) -> Result<String, ClientError> {
        let res = self
            .http
            .get(format!("{}/v1/games/{id}/picture.svg", self.base))
            .send()
            .await?;
        let status = res.status().as_u16();
        let text = res.text().await?;
        if status >= 300 {
            return Err(match serde_json::from_str(&text) {
                Ok(problem) => ClientError::from_problem(problem),
                Err(_) => ClientError::Protocol(format!("status {status}: {text}")),
            });
        }
        Ok(text)
    }

    /// `GET /v1/adversaries`.
    pub async fn adversaries(&self) -> Result<Value, ClientError> {
        self.get("/v1/adversaries").await
    }

    /// `POST /v1/games` with `request` (`{"adversary", "params", "seed"?, ...}`).
    pub async fn create(&self, request: &Value) -> Result<Session, ClientError> {
        let (status, created) = self
            .json(
                self.http
                    .post(format!("{}/v1/games", self.base))
                    .json(request),
            )
            .await?;
        if status != 201 {
            return Err(ClientError::from_problem(created));
        }
        let field = |k: &str| {
            created[k]
                .as_str()
                .map(str::to_string)
                .ok_or_else(|| ClientError::Protocol(format!("the creation reply has no {k}")))
        };
        Ok(Session {
            id: field("id")?,
            token: field("token")?,
            seq: 0,
            status: field("status")?,
            created: created.clone(),
            client: self.clone(),
            socket: None,
        })
    }

    /// Resumes a game from its id and token (after a crash): reads the snapshot for `seq`.
    pub async fn resume(&self, id: &str, token: &str) -> Result<Session, ClientError> {
        let snapshot = self.get(&format!("/v1/games/{id}")).await?;
        Ok(Session {
            id: id.to_string(),
            token: token.to_string(),
            seq: snapshot["seq"].as_u64().unwrap_or(0),
            status: snapshot["status"].as_str().unwrap_or("running").to_string(),
            created: snapshot,
            client: self.clone(),
            socket: None,
        })
    }
}

/// One game being played: its id, token and the next `seq`.
#[derive(Debug)]
pub struct Session {
    /// The game id.
    pub id: String,
    /// The move token.
    pub token: String,
    /// The `seq` of the next move request.
    pub seq: u64,
    /// `running`, `finished`, `truncated`, `resigned` or `abandoned`, as of the last answer.
    pub status: String,
    /// The creation reply (or the snapshot, for a resumed game).
    pub created: Value,
    client: Client,
    socket: Option<WebSocketStream<MaybeTlsStream<TcpStream>>>,
}

impl Session {
    /// Sends the next moves over the WebSocket from now on.
    pub async fn connect_websocket(&mut self) -> Result<(), ClientError> {
        let ws_base = self
            .client
            .base
            .replacen("http://", "ws://", 1)
            .replacen("https://", "wss://", 1);
        let url = format!("{ws_base}/v1/games/{}/ws?token={}", self.id, self.token);
        let tls = tokio_tungstenite::Connector::Rustls(tls_config());
        let (socket, _) =
            tokio_tungstenite::connect_async_tls_with_config(url, None, false, Some(tls)).await?;
        self.socket = Some(socket);
        Ok(())
    }

    /// Whether moves go over the WebSocket.
    pub fn uses_websocket(&self) -> bool {
        self.socket.is_some()
    }

    /// Sends one move request with the current `seq`; an accepted request advances it.
    pub async fn send(&mut self, moves: Value) -> Result<Outcome, ClientError> {
        let (ok, body) = match &mut self.socket {
            Some(socket) => {
                let frame = json!({"type": "move", "seq": self.seq, "moves": moves});
                socket.send(Message::text(frame.to_string())).await?;
                let reply = loop {
                    match socket.next().await {
                        Some(Ok(Message::Text(t))) => break t,
                        Some(Ok(Message::Close(_))) | None => {
                            return Err(ClientError::Protocol(
                                "the server closed the socket".into(),
                            ));
                        }
                        Some(Ok(_)) => continue,
                        Some(Err(e)) => return Err(e.into()),
                    }
                };
                let mut frame: Value = serde_json::from_str(reply.as_str())
                    .map_err(|e| ClientError::Protocol(format!("a frame is not JSON: {e}")))?;
                match frame["type"].as_str() {
                    Some("observation") => (true, frame),
                    Some("error") => (false, frame["problem"].take()),
                    _ => return Err(ClientError::Protocol(format!("unknown frame {frame}"))),
                }
            }
            None => {
                let url = format!("{}/v1/games/{}/moves", self.client.base, self.id);
                let req = self
                    .client
                    .http
                    .post(url)
                    .bearer_auth(&self.token)
                    .json(&json!({"seq": self.seq, "moves": moves}));
                let (status, body) = self.client.json(req).await?;
                (status == 200, body)
            }
        };
        let track = |s: &mut Session, v: &Value| {
            s.seq = v["seq"].as_u64().unwrap_or(s.seq);
            let status = v
                .get("status")
                .filter(|s| s.is_string())
                .or(v.get("game_status"));
            if let Some(st) = status.and_then(Value::as_str) {
                s.status = st.to_string();
            }
        };
        if ok {
            track(self, &body);
            return Ok(Outcome::Reply(body));
        }
        if body["code"] == "illegal_move" {
            track(self, &body);
            return Ok(Outcome::Illegal(body));
        }
        Err(ClientError::from_problem(body))
    }

    /// `GET /v1/games/{id}/result` (a `game_running` problem while it runs).
    pub async fn result(&self) -> Result<Value, ClientError> {
        self.client
            .get(&format!("/v1/games/{}/result", self.id))
            .await
    }

    /// `GET /v1/games/{id}`: the snapshot.
    pub async fn snapshot(&self) -> Result<Value, ClientError> {
        self.client.get(&format!("/v1/games/{}", self.id)).await
    }

    /// `POST /v1/games/{id}/resign`: ends a running game as `resigned` (it gives its place
    /// among the address's running games back) and returns the reply, `{"seq", "status",
    /// "result"}`. Resigning again answers the same; a game that ended otherwise is a
    /// `game_finished` problem.
    pub async fn resign(&mut self) -> Result<Value, ClientError> {
        self.close().await;
        let url = format!("{}/v1/games/{}/resign", self.client.base, self.id);
        let req = self.client.http.post(url).bearer_auth(&self.token);
        let (status, body) = self.client.json(req).await?;
        if status != 200 {
            return Err(ClientError::from_problem(body));
        }
        self.status = body["status"].as_str().unwrap_or("resigned").to_string();
        self.seq = body["seq"].as_u64().unwrap_or(self.seq);
        Ok(body)
    }

    /// Resigns the game if it is still running, for a client that leaves it: a failure to
    /// resign is only reported, since the game then ends by the server's idle timeout.
    pub async fn resign_if_running(&mut self) {
        if self.status == "running"
            && let Err(e) = self.resign().await
        {
            eprintln!(
                "could not resign game {} ({e}): it stays running until the server's idle \
                 timeout ends it; resume it, or resign it (POST /v1/games/{}/resign), with its \
                 token {}",
                self.id, self.id, self.token
            );
        }
    }

    /// Closes the WebSocket, if one is open.
    pub async fn close(&mut self) {
        if let Some(mut s) = self.socket.take() {
            let _ = s.close(None).await;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::with_causes;

    /// An error with a message and, maybe, a cause.
    #[derive(Debug)]
    struct Layer(&'static str, Option<Box<Layer>>);

    impl std::fmt::Display for Layer {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(self.0)
        }
    }

    impl std::error::Error for Layer {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            self.1.as_deref().map(|c| c as _)
        }
    }

    #[test]
    fn causes_follow_the_error_and_a_repeated_one_is_left_out() {
        let refused = Layer("connection refused", None);
        assert_eq!(with_causes(&refused), "connection refused");
        let chain = Layer(
            "error sending request for url (https://x/)",
            Some(Box::new(Layer(
                "tcp connect error: connection refused",
                Some(Box::new(refused)),
            ))),
        );
        assert_eq!(
            with_causes(&chain),
            "error sending request for url (https://x/): tcp connect error: connection refused"
        );
    }
}
