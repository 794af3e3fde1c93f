//! The accept loop: hyper's connection builder with a header read timeout (which
//! `axum::serve` does not set), the peer address for per-client limits, and a graceful end.

use super::limits::Limits;
use axum::Router;
use axum::extract::{ConnectInfo, Request};
use axum::http::{HeaderMap, header};
use forwarded_header_value::ForwardedHeaderValue;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto::Builder;
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use ipnet::IpNet;
use std::future::Future;
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tower::ServiceExt;

/// The client a request comes from, as per-client limits, the access log and the 429s see it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClientAddr(pub IpAddr);

/// Who the client of a connection is: its peer, unless the peer is a trusted proxy, whose
/// `Forwarded` (RFC 7239) or else `X-Forwarded-For` header then names the client: the
/// nearest address in it that is not itself a trusted proxy. A header from anyone else, or
/// one that does not parse, changes nothing.
#[derive(Clone, Debug, Default)]
pub struct ClientAddresses {
    trusted: Arc<[IpNet]>,
}

impl ClientAddresses {
    /// Trusting the proxies in `trusted` (none: every peer is its own client).
    pub fn new(trusted: Vec<IpNet>) -> ClientAddresses {
        ClientAddresses {
            trusted: trusted.into(),
        }
    }

    fn trusts(&self, ip: IpAddr) -> bool {
        // An IPv4 peer may arrive as an IPv4-mapped IPv6 address on a dual-stack socket.
        let ip = match ip {
            IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(ip, IpAddr::V4),
            v4 => v4,
        };
        self.trusted.iter().any(|net| net.contains(&ip))
    }

    /// The client of a request from `peer` with `headers`.
    pub fn client(&self, peer: IpAddr, headers: &HeaderMap) -> IpAddr {
        if self.trusted.is_empty() || !self.trusts(peer) {
            return peer;
        }
        let forwarded = |name: header::HeaderName| {
            let values: Vec<&str> = headers
                .get_all(name)
                .iter()
                .filter_map(|v| v.to_str().ok())
                .collect();
            (!values.is_empty()).then(|| values.join(","))
        };
        let hops = if let Some(value) = forwarded(header::FORWARDED) {
            ForwardedHeaderValue::from_forwarded(&value).ok()
        } else if let Some(value) = forwarded(header::HeaderName::from_static("x-forwarded-for")) {
            ForwardedHeaderValue::from_x_forwarded_for(&value).ok()
        } else {
            None
        };
        let Some(hops) = hops else {
            return peer;
        };
        // From the nearest hop outwards, past the proxies trusted to tell the truth.
        let mut client = peer;
        for hop in hops.iter().rev() {
            match hop.forwarded_for_ip() {
                Some(ip) if self.trusts(client) => {
                    client = ip;
                    if !self.trusts(ip) {
                        break;
                    }
                }
                _ => break,
            }
        }
        client
    }
}

/// How long shutdown waits for requests in flight before it drops their connections.
const DRAIN_TIMEOUT: Duration = Duration::from_secs(10);

/// Serves `router` on `listener` until `shutdown` completes; then stops accepting, lets the
/// requests in flight finish (up to 10 s) and returns. Upgraded WebSockets are not waited for
/// here: they watch the server's shutdown token themselves.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    limits: &Limits,
    clients: ClientAddresses,
    shutdown: impl Future<Output = ()> + Send,
) -> std::io::Result<()> {
    let mut builder = Builder::new(TokioExecutor::new());
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_read_timeout);
    builder
        .http2()
        .timer(TokioTimer::new())
        // A silent HTTP/2 client is found out by pings, as a silent HTTP/1 one by the header
        // timeout.
        .keep_alive_interval(limits.header_read_timeout)
        .keep_alive_timeout(limits.header_read_timeout);
    let graceful = GracefulShutdown::new();
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        let (stream, peer) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(accepted) => accepted,
                Err(e) => {
                    // Out of file descriptors or a connection reset before it was accepted:
                    // the listener is fine, so wait a moment rather than spin or stop.
                    tracing::warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let clients = clients.clone();
        let service = router
            .clone()
            .map_request(move |mut req: Request<hyper::body::Incoming>| {
                let client = clients.client(peer.ip(), req.headers());
                req.extensions_mut().insert(ConnectInfo::<SocketAddr>(peer));
                req.extensions_mut().insert(ClientAddr(client));
                req
            });
        let connection = builder
            .serve_connection_with_upgrades(TokioIo::new(stream), TowerToHyperService::new(service))
            .into_owned();
        let connection = graceful.watch(connection);
        tokio::spawn(async move {
            // A client that goes away mid-request, or one cut off by a timeout, ends here.
            if let Err(e) = connection.await {
                tracing::debug!(error = %e, %peer, "connection ended with an error");
            }
        });
    }
    drop(listener);
    if tokio::time::timeout(DRAIN_TIMEOUT, graceful.shutdown())
        .await
        .is_err()
    {
        tracing::warn!("requests were still running {DRAIN_TIMEOUT:?} after shutdown; dropped");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::ClientAddresses;
    use axum::http::{HeaderMap, HeaderValue};
    use std::net::IpAddr;

    fn ip(s: &str) -> IpAddr {
        s.parse().unwrap()
    }

    fn headers(pairs: &[(&'static str, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (name, value) in pairs {
            h.append(*name, HeaderValue::from_str(value).unwrap());
        }
        h
    }

    /// Behind one trusted proxy (10.0.0.0/8), the client is the nearest untrusted hop of
    /// `Forwarded` (RFC 7239, preferred) or else `X-Forwarded-For`; from anyone else, or with
    /// a header that does not parse, it is the connection's peer.
    #[test]
    fn the_client_is_taken_from_a_trusted_proxy_s_header_only() {
        let clients = ClientAddresses::new(vec!["10.0.0.0/8".parse().unwrap()]);
        let proxy = ip("10.0.0.5");
        let forwarded = headers(&[("forwarded", "for=203.0.113.7;proto=https")]);
        assert_eq!(clients.client(proxy, &forwarded), ip("203.0.113.7"));
        let quoted_v6 = headers(&[("forwarded", "for=\"[2001:db8::1]:4711\"")]);
        assert_eq!(clients.client(proxy, &quoted_v6), ip("2001:db8::1"));
        let xff = headers(&[("x-forwarded-for", "198.51.100.2")]);
        assert_eq!(clients.client(proxy, &xff), ip("198.51.100.2"));
        // Forwarded wins over X-Forwarded-For.
        let both = headers(&[
            ("forwarded", "for=203.0.113.7"),
            ("x-forwarded-for", "198.51.100.2"),
        ]);
        assert_eq!(clients.client(proxy, &both), ip("203.0.113.7"));
        // A chain through two trusted proxies: the client is the first hop that is not one;
        // what a client wrote before it (a spoofed hop) is not believed.
        let chain = headers(&[("x-forwarded-for", "192.0.2.66, 198.51.100.2, 10.1.1.1")]);
        assert_eq!(clients.client(proxy, &chain), ip("198.51.100.2"));
        let chain = headers(&[(
            "forwarded",
            "for=192.0.2.66, for=198.51.100.2, for=10.1.1.1",
        )]);
        assert_eq!(clients.client(proxy, &chain), ip("198.51.100.2"));
        // The same headers from a peer that is not a trusted proxy change nothing.
        let stranger = ip("192.0.2.1");
        assert_eq!(clients.client(stranger, &forwarded), stranger);
        assert_eq!(clients.client(stranger, &xff), stranger);
        // A header that does not parse, or names no address, changes nothing either.
        let garbage = headers(&[("forwarded", "for=;;=")]);
        assert_eq!(clients.client(proxy, &garbage), proxy);
        let hidden = headers(&[("forwarded", "for=unknown")]);
        assert_eq!(clients.client(proxy, &hidden), proxy);
        // An IPv4 proxy seen as an IPv4-mapped IPv6 peer is still trusted.
        assert_eq!(
            clients.client(ip("::ffff:10.0.0.5"), &forwarded),
            ip("203.0.113.7")
        );
        // Trusting nobody: every peer is its own client.
        assert_eq!(
            ClientAddresses::new(Vec::new()).client(proxy, &forwarded),
            proxy
        );
    }
}
