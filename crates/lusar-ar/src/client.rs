//! lusar's OpenIGTLink client: connects, sends queries, receives and decodes messages (used by the tests and
//! available to any program that reads a server, lusar's or another).

use std::io::Write;
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::Duration;

use crate::error::{ArError, Result};
use crate::igtl::{CodecError, Content, Limits, Message, Timestamp, read_message};

/// A connection to an OpenIGTLink server.
#[derive(Debug)]
pub struct Client {
    stream: TcpStream,
    limits: Limits,
    version: u16,
}

impl Client {
    /// Connects within `timeout`; received messages are capped by [`Limits::default`]; queries are sent with header
    /// version 1.
    pub fn connect(addr: impl ToSocketAddrs, timeout: Duration) -> Result<Self> {
        let net = |context: &str| {
            let context = context.to_string();
            move |source| ArError::Net { context, source }
        };
        let addrs: Vec<SocketAddr> = addr.to_socket_addrs().map_err(net("resolve"))?.collect();
        let mut last = None;
        for a in addrs {
            match TcpStream::connect_timeout(&a, timeout) {
                Ok(stream) => {
                    stream.set_nodelay(true).map_err(net("nodelay"))?;
                    return Ok(Self {
                        stream,
                        limits: Limits::default(),
                        version: crate::igtl::HEADER_VERSION_1,
                    });
                }
                Err(e) => last = Some(e),
            }
        }
        Err(ArError::Net {
            context: "connect".into(),
            source: last.unwrap_or_else(|| std::io::Error::other("no address")),
        })
    }

    /// Sets the header version of the queries sent (1 or 2).
    pub fn set_version(&mut self, version: u16) {
        self.version = version;
    }

    /// Sets the read timeout (`None`: block). A timeout inside a message leaves the stream out of step: treat it as
    /// the end of the connection.
    pub fn set_read_timeout(&self, timeout: Option<Duration>) -> Result<()> {
        self.stream
            .set_read_timeout(timeout)
            .map_err(|source| ArError::Net {
                context: "read timeout".into(),
                source,
            })
    }

    /// Sets the cap on received bodies.
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
    }

    /// Sends a message.
    pub fn send(&mut self, message: &Message) -> Result<()> {
        let bytes = message.encode()?;
        self.send_raw(&bytes)
    }

    /// Sends bytes as they are (tests send garbage this way).
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<()> {
        self.stream.write_all(bytes).map_err(|source| ArError::Net {
            context: "send".into(),
            source,
        })
    }

    /// Sends a query: `GET_<TYPE>`, `STT_<TYPE>` or `STP_<TYPE>` for `device` (empty: all).
    pub fn query(&mut self, content: Content, device: &str) -> Result<()> {
        let mut m = Message::new(device, Timestamp::now(), content);
        m.version = self.version;
        self.send(&m)
    }

    /// Receives the next message.
    pub fn receive(&mut self) -> std::result::Result<Message, CodecError> {
        read_message(&mut self.stream, &self.limits)
    }

    /// Closes both directions.
    pub fn close(self) {
        let _ = self.stream.shutdown(std::net::Shutdown::Both);
    }
}
