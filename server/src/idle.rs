//! Closing connections whose peer has gone quiet.
//!
//! HTTP/2 keepalive closes a connection whose peer stops answering pings,
//! but only once the connection has been set up: a client that opens a TCP
//! or Unix connection and never sends its preface is never pinged, and
//! would hold its task and file descriptor for ever. [`IdleLimited`] wraps
//! each accepted connection and fails its reads once nothing has arrived
//! from the peer for the idle timeout, which ends the connection.
//!
//! A healthy client is never idle that long: it answers the server's
//! keepalive pings (and acknowledges the data of a watch with window
//! updates), so [`crate::transport::Transport::check`] requires the idle
//! timeout to exceed a ping's interval plus its timeout.

use std::future::Future;
use std::io;
use std::pin::Pin;
use std::task::{Context, Poll};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::time::{Instant, Sleep};
use tonic::transport::server::Connected;

/// A connection whose reads fail after `idle` without a byte from the peer.
pub struct IdleLimited<IO> {
    io: IO,
    idle: Duration,
    deadline: Pin<Box<Sleep>>,
}

impl<IO> IdleLimited<IO> {
    pub fn new(io: IO, idle: Duration) -> IdleLimited<IO> {
        IdleLimited { io, idle, deadline: Box::pin(tokio::time::sleep(idle)) }
    }
}

impl<IO: AsyncRead + Unpin> AsyncRead for IdleLimited<IO> {
    fn poll_read(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &mut ReadBuf<'_>) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        match Pin::new(&mut self.io).poll_read(cx, buf) {
            Poll::Ready(result) => {
                if buf.filled().len() > before {
                    let next = Instant::now() + self.idle;
                    self.deadline.as_mut().reset(next);
                }
                Poll::Ready(result)
            }
            Poll::Pending => match self.deadline.as_mut().poll(cx) {
                Poll::Ready(()) => Poll::Ready(Err(io::Error::new(
                    io::ErrorKind::TimedOut,
                    format!("nothing received for {:?}", self.idle),
                ))),
                Poll::Pending => Poll::Pending,
            },
        }
    }
}

impl<IO: AsyncWrite + Unpin> AsyncWrite for IdleLimited<IO> {
    fn poll_write(mut self: Pin<&mut Self>, cx: &mut Context<'_>, data: &[u8]) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.io).poll_write(cx, data)
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.io).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.io).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.io).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }
}

/// The peer is the wrapped connection's: identity reads it from here.
impl<IO: Connected> Connected for IdleLimited<IO> {
    type ConnectInfo = IO::ConnectInfo;

    fn connect_info(&self) -> Self::ConnectInfo {
        self.io.connect_info()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tokio::io::{AsyncReadExt, AsyncWriteExt};

    #[tokio::test]
    async fn a_quiet_peer_times_out_and_a_talking_one_does_not() {
        let (near, mut far) = tokio::io::duplex(64);
        let idle = Duration::from_millis(400);
        let mut conn = IdleLimited::new(near, idle);
        let mut byte = [0u8; 1];
        // A byte every 100 ms keeps the connection alive for three idle periods.
        let start = std::time::Instant::now();
        while start.elapsed() < 3 * idle {
            tokio::time::sleep(Duration::from_millis(100)).await;
            far.write_all(b"x").await.unwrap();
            conn.read_exact(&mut byte).await.unwrap();
        }
        let quiet_from = std::time::Instant::now();
        let quiet = conn.read(&mut byte).await.unwrap_err();
        assert_eq!(quiet.kind(), io::ErrorKind::TimedOut);
        assert!(quiet_from.elapsed() >= idle, "closed after {:?}", quiet_from.elapsed());
    }
}
