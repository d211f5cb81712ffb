//! The connection loop: hyper's HTTP/1 connections over tokio, each
//! request routed by axum. Ours rather than `axum::serve` for what that
//! leaves unset: a client must send its request headers within
//! `--header-timeout` (a slow client cannot hold connections open for
//! ever), and on SIGTERM or Ctrl-C the loop stops accepting and waits for
//! the requests under way.
//!
//! Architecture invariant: no HTTP parsing here; hyper reads and writes
//! the protocol, axum routes.

use axum::Router;
use axum::extract::ConnectInfo;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::net::SocketAddr;
use std::time::Duration;
use tokio::net::TcpListener;

/// Serves `app` on `listener` until `stop` resolves, then waits for the
/// connections under way.
pub(crate) async fn serve(
    listener: TcpListener,
    app: Router,
    header_timeout: Duration,
    stop: impl std::future::Future<Output = ()>,
) {
    let graceful = GracefulShutdown::new();
    let mut stop = std::pin::pin!(stop);
    loop {
        let (stream, peer) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(accepted) => accepted,
                // Out of descriptors, a reset before accept: the next
                // connection may fare better.
                Err(_) => {
                    tokio::time::sleep(Duration::from_millis(10)).await;
                    continue;
                }
            },
            () = &mut stop => break,
        };
        // Small JSON answers go out at once rather than waiting for an ACK.
        let _ = stream.set_nodelay(true);
        // The client's address, for the per-client session limit.
        let routed = app
            .clone()
            .layer(axum::Extension(ConnectInfo::<SocketAddr>(peer)));
        let connection = hyper::server::conn::http1::Builder::new()
            .timer(TokioTimer::new())
            .header_read_timeout(header_timeout)
            .serve_connection(TokioIo::new(stream), TowerToHyperService::new(routed));
        let watched = graceful.watch(connection);
        tokio::spawn(async move {
            // A connection's error (a timeout, a reset) ends that connection only.
            let _ = watched.await;
        });
    }
    graceful.shutdown().await;
}
