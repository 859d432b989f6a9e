//! The OpenIGTLink server: one listener, a reader and a writer thread per client, bounded per-client queues.
//!
//! - **Who may connect.** OpenIGTLink has no authentication or encryption (the spec defines none), so the default
//!   address is loopback; binding another address is the caller's explicit choice. At most
//!   [`ServerConfig::max_clients`] clients are served; one more is sent a STATUS "busy" and closed.
//! - **Slow clients never stall the others.** [`Server::publish`] encodes a frame once, shares it between clients
//!   and puts it in each client's queue of at most [`ServerConfig::queue_frames`] frames; a full queue drops its
//!   oldest frame. Each client's writer thread drains its own queue; a write that blocks longer than
//!   [`ServerConfig::write_timeout`] ends that client.
//! - **Hostile input.** A client's messages are read with a cap of [`ServerConfig::max_request_bytes`] on the body
//!   (a client sends only queries). A message with a bad CRC or content is skipped (the stream is still in step); a
//!   header that is garbage, an oversized body or a connection that ends mid-message closes that client only.
//! - **Queries** (spec, "Query and streaming control", <http://openigtlink.org/protocols/v2_query.html>):
//!   `GET_TRANS` (the type name OpenIGTLink gives the TRANSFORM query, `TYPE` being 12 bytes; the device named, or every transform when the name is empty), `GET_IMAGE`, `GET_STATUS` are
//!   answered from the latest frame; `STT_TRANS`/`STT_TDATA` and `STT_IMAGE` start, `STP_` stop, the streaming
//!   of transforms or images to that client, answered with `RTS_<TYPE>` of one byte (0 done, 1 not supported).
//!   Every client starts with both streams on (as PlusServer pushes to every client). Other types are skipped.
//! - **Versions.** Messages go out with [`ServerConfig::header_version`]; a client that sends a header-version-2
//!   message is answered and streamed in version 2 from then on.

use std::collections::VecDeque;
use std::io::Write;
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU16, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::encode::{image_message, status_message, transform_message, transform_messages};
use crate::error::{ArError, Result};
use crate::igtl::codec::read_raw;
use crate::igtl::message::status_code;
use crate::igtl::{
    CodecError, Content, HEADER_VERSION_1, HEADER_VERSION_2, Limits, Message, Timestamp,
};
use crate::source::{IMAGE, IMAGE_TO_PROBE, PROBE_TO_REFERENCE, StreamFrame};

/// OpenIGTLink's registered port (IANA 18944), PlusServer's and Slicer's default.
pub const DEFAULT_PORT: u16 = 18944;
/// Default client cap: a few viewers and recorders; each costs two threads and one queue.
pub const DEFAULT_MAX_CLIENTS: usize = 16;
/// Default queue length per client: 8 frames is about a quarter of a second at 30 frames/s, enough to ride out a
/// scheduling hiccup, short enough that a slow viewer sees recent frames.
pub const DEFAULT_QUEUE_FRAMES: usize = 8;
/// Default cap on a client's message body: queries are empty or tiny (STT_TDATA's is 36 bytes); 64 KiB leaves room
/// for v3 metadata and refuses anything image-sized.
pub const DEFAULT_MAX_REQUEST_BYTES: u64 = 64 << 10;
/// Default write timeout: a client that accepts no byte for this long is gone or stuck.
pub const DEFAULT_WRITE_TIMEOUT: Duration = Duration::from_secs(5);
/// Replies (to GET_/STT_/STP_) held per client at most; more are dropped oldest first, as frames.
const MAX_QUEUED_REPLIES: usize = 64;
/// How often the accept loop looks at the stop flag.
const ACCEPT_POLL: Duration = Duration::from_millis(10);

/// Server settings.
#[derive(Clone, Debug)]
pub struct ServerConfig {
    /// Address to listen on (default `127.0.0.1:18944`: loopback, OpenIGTLink has no authentication).
    pub addr: SocketAddr,
    /// Clients served at once (default [`DEFAULT_MAX_CLIENTS`]).
    pub max_clients: usize,
    /// Frames queued per client before the oldest is dropped (default [`DEFAULT_QUEUE_FRAMES`]).
    pub queue_frames: usize,
    /// Largest body accepted from a client (default [`DEFAULT_MAX_REQUEST_BYTES`]).
    pub max_request_bytes: u64,
    /// Header version of what is sent (default 1: protocol v2 framing; 2 for v3 with metadata).
    pub header_version: u16,
    /// Write timeout per client (default [`DEFAULT_WRITE_TIMEOUT`]).
    pub write_timeout: Duration,
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], DEFAULT_PORT)),
            max_clients: DEFAULT_MAX_CLIENTS,
            queue_frames: DEFAULT_QUEUE_FRAMES,
            max_request_bytes: DEFAULT_MAX_REQUEST_BYTES,
            header_version: HEADER_VERSION_1,
            write_timeout: DEFAULT_WRITE_TIMEOUT,
        }
    }
}

/// Counters since the server started.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ServerStats {
    /// Clients connected now.
    pub clients_now: usize,
    /// Clients accepted.
    pub clients_accepted: u64,
    /// Clients refused because the server was full.
    pub clients_refused: u64,
    /// Clients closed because of broken framing (garbage header, oversized body, end mid-message).
    pub clients_dropped_bad_input: u64,
    /// Frames published.
    pub frames_published: u64,
    /// Frames dropped from full queues (summed over clients).
    pub frames_dropped: u64,
    /// Messages received from clients and understood.
    pub messages_received: u64,
    /// Messages skipped: bad CRC or content (stream in step), or a type the server does not answer.
    pub messages_skipped: u64,
}

#[derive(Default)]
struct Counters {
    clients_accepted: AtomicU64,
    clients_refused: AtomicU64,
    clients_dropped_bad_input: AtomicU64,
    frames_published: AtomicU64,
    frames_dropped: AtomicU64,
    messages_received: AtomicU64,
    messages_skipped: AtomicU64,
}

/// One frame encoded in both header versions: transforms and image apart, so a client can have either stopped.
#[derive(Debug)]
struct EncodedFrame {
    transforms: [Vec<u8>; 2],
    image: [Option<Vec<u8>>; 2],
}

#[derive(Default)]
struct Queue {
    frames: VecDeque<Arc<EncodedFrame>>,
    replies: VecDeque<Vec<u8>>,
    closed: bool,
}

struct ClientState {
    queue: Mutex<Queue>,
    ready: Condvar,
    socket: TcpStream,
    version: AtomicU16,
    send_transforms: AtomicBool,
    send_images: AtomicBool,
}

impl ClientState {
    fn lock(&self) -> MutexGuard<'_, Queue> {
        self.queue.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
        let _ = self.socket.shutdown(Shutdown::Both);
    }

    fn reply(&self, bytes: Vec<u8>) {
        let mut q = self.lock();
        if q.replies.len() >= MAX_QUEUED_REPLIES {
            q.replies.pop_front();
        }
        q.replies.push_back(bytes);
        drop(q);
        self.ready.notify_one();
    }
}

struct Shared {
    config: ServerConfig,
    stop: AtomicBool,
    clients: Mutex<Vec<Arc<ClientState>>>,
    connected: AtomicUsize,
    latest: Mutex<Option<Arc<StreamFrame>>>,
    threads: Mutex<Vec<JoinHandle<()>>>,
    counters: Counters,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// A running server. Dropping it stops it ([`Server::shutdown`]).
pub struct Server {
    shared: Arc<Shared>,
    accept: Option<JoinHandle<()>>,
    local_addr: SocketAddr,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server")
            .field("local_addr", &self.local_addr)
            .field("config", &self.shared.config)
            .finish_non_exhaustive()
    }
}

fn version_index(version: u16) -> usize {
    usize::from(version == HEADER_VERSION_2)
}

impl Server {
    /// Binds and starts accepting clients.
    pub fn bind(config: ServerConfig) -> Result<Self> {
        if config.header_version != HEADER_VERSION_1 && config.header_version != HEADER_VERSION_2 {
            return Err(CodecError::UnsupportedVersion(config.header_version).into());
        }
        let net = |context: String| move |source| ArError::Net { context, source };
        let listener =
            TcpListener::bind(config.addr).map_err(net(format!("bind {}", config.addr)))?;
        let local_addr = listener.local_addr().map_err(net("local address".into()))?;
        listener
            .set_nonblocking(true)
            .map_err(net("non-blocking listener".into()))?;
        let shared = Arc::new(Shared {
            config: ServerConfig {
                queue_frames: config.queue_frames.max(1),
                ..config
            },
            stop: AtomicBool::new(false),
            clients: Mutex::new(Vec::new()),
            connected: AtomicUsize::new(0),
            latest: Mutex::new(None),
            threads: Mutex::new(Vec::new()),
            counters: Counters::default(),
        });
        let s = Arc::clone(&shared);
        let accept = std::thread::Builder::new()
            .name("igtl-accept".into())
            .spawn(move || accept_loop(&s, &listener))
            .map_err(net("spawn the accept thread".into()))?;
        Ok(Self {
            shared,
            accept: Some(accept),
            local_addr,
        })
    }

    /// The address bound (with the port the system chose when the config asked for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        self.shared.connected.load(Ordering::SeqCst)
    }

    /// Waits until at least `n` clients are connected or `timeout` passes; returns whether they are.
    pub fn wait_for_clients(&self, n: usize, timeout: Duration) -> bool {
        let start = std::time::Instant::now();
        while self.client_count() < n {
            if start.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(ACCEPT_POLL);
        }
        true
    }

    /// Sends a frame to every client that streams it (queued; a full queue drops its oldest frame), time-stamped
    /// now, and keeps it as the answer to GET_ queries.
    pub fn publish(&self, frame: StreamFrame) -> Result<()> {
        let ts = Timestamp::now();
        let encoded = Arc::new(EncodedFrame {
            transforms: [
                transform_messages(HEADER_VERSION_1, &frame, ts)?,
                transform_messages(HEADER_VERSION_2, &frame, ts)?,
            ],
            image: [
                image_message(HEADER_VERSION_1, &frame, ts)?,
                image_message(HEADER_VERSION_2, &frame, ts)?,
            ],
        });
        *lock(&self.shared.latest) = Some(Arc::new(frame));
        let clients: Vec<_> = lock(&self.shared.clients).clone();
        let c = &self.shared.counters;
        for client in clients {
            let mut q = client.lock();
            if q.closed {
                continue;
            }
            if q.frames.len() >= self.shared.config.queue_frames {
                q.frames.pop_front();
                c.frames_dropped.fetch_add(1, Ordering::Relaxed);
            }
            q.frames.push_back(Arc::clone(&encoded));
            drop(q);
            client.ready.notify_one();
        }
        c.frames_published.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// The counters.
    pub fn stats(&self) -> ServerStats {
        let c = &self.shared.counters;
        ServerStats {
            clients_now: self.client_count(),
            clients_accepted: c.clients_accepted.load(Ordering::Relaxed),
            clients_refused: c.clients_refused.load(Ordering::Relaxed),
            clients_dropped_bad_input: c.clients_dropped_bad_input.load(Ordering::Relaxed),
            frames_published: c.frames_published.load(Ordering::Relaxed),
            frames_dropped: c.frames_dropped.load(Ordering::Relaxed),
            messages_received: c.messages_received.load(Ordering::Relaxed),
            messages_skipped: c.messages_skipped.load(Ordering::Relaxed),
        }
    }

    /// Waits (up to `timeout`) until every client's queue is empty: every published frame was handed to the
    /// sockets. Returns whether they all drained.
    pub fn flush(&self, timeout: Duration) -> bool {
        let start = std::time::Instant::now();
        loop {
            let pending = lock(&self.shared.clients).iter().any(|c| {
                let q = c.lock();
                !q.closed && (!q.frames.is_empty() || !q.replies.is_empty())
            });
            if !pending {
                return true;
            }
            if start.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(ACCEPT_POLL);
        }
    }

    /// Stops accepting, closes every client and joins every thread.
    pub fn shutdown(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.accept.take() {
            let _ = h.join();
        }
        for c in lock(&self.shared.clients).iter() {
            c.close();
        }
        let threads: Vec<_> = lock(&self.shared.threads).drain(..).collect();
        for t in threads {
            let _ = t.join();
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop();
    }
}

fn accept_loop(shared: &Arc<Shared>, listener: &TcpListener) {
    while !shared.stop.load(Ordering::SeqCst) {
        match listener.accept() {
            Ok((socket, _)) => admit(shared, socket),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(ACCEPT_POLL),
            Err(_) => std::thread::sleep(ACCEPT_POLL),
        }
    }
}

fn admit(shared: &Arc<Shared>, mut socket: TcpStream) {
    let config = &shared.config;
    let setup = socket
        .set_nonblocking(false)
        .and_then(|()| socket.set_write_timeout(Some(config.write_timeout)))
        .and_then(|()| socket.set_nodelay(true));
    if setup.is_err() {
        return;
    }
    if shared.connected.load(Ordering::SeqCst) >= config.max_clients {
        shared
            .counters
            .clients_refused
            .fetch_add(1, Ordering::Relaxed);
        if let Ok(bytes) = status_message(
            config.header_version,
            "",
            status_code::BUSY,
            "TOO_MANY_CLIENTS",
            &format!("lusar serves at most {} clients", config.max_clients),
            Timestamp::now(),
        ) {
            let _ = socket.write_all(&bytes);
        }
        let _ = socket.shutdown(Shutdown::Both);
        return;
    }
    let (Ok(reader), Ok(handle)) = (socket.try_clone(), socket.try_clone()) else {
        return;
    };
    let client = Arc::new(ClientState {
        queue: Mutex::new(Queue::default()),
        ready: Condvar::new(),
        socket: handle,
        version: AtomicU16::new(config.header_version),
        send_transforms: AtomicBool::new(true),
        send_images: AtomicBool::new(true),
    });
    // Listed before counted: a client that `wait_for_clients` counts receives the next published frame.
    lock(&shared.clients).push(Arc::clone(&client));
    shared.connected.fetch_add(1, Ordering::SeqCst);
    shared
        .counters
        .clients_accepted
        .fetch_add(1, Ordering::Relaxed);
    let (s1, c1) = (Arc::clone(shared), Arc::clone(&client));
    let writer = std::thread::Builder::new()
        .name("igtl-write".into())
        .spawn(move || write_loop(&c1, socket));
    let (s2, c2) = (Arc::clone(shared), Arc::clone(&client));
    let reader_thread = std::thread::Builder::new()
        .name("igtl-read".into())
        .spawn(move || {
            read_loop(&s2, &c2, reader);
            c2.close();
            // The reader ends last for a client (a writer's failure shuts the socket, which ends the read): it
            // takes the client off the list.
            lock(&s2.clients).retain(|c| !Arc::ptr_eq(c, &c2));
            s2.connected.fetch_sub(1, Ordering::SeqCst);
        });
    let mut threads = lock(&s1.threads);
    match (writer, reader_thread) {
        (Ok(w), Ok(r)) => {
            threads.retain(|t| !t.is_finished());
            threads.push(w);
            threads.push(r);
        }
        (w, r) => {
            // Could not start both: close the client; whichever thread started ends on the closed socket.
            client.close();
            threads.extend(w.ok());
            threads.extend(r.ok());
            drop(threads);
            if lock(&s1.clients).iter().any(|c| Arc::ptr_eq(c, &client)) {
                lock(&s1.clients).retain(|c| !Arc::ptr_eq(c, &client));
                s1.connected.fetch_sub(1, Ordering::SeqCst);
            }
        }
    }
}

fn write_loop(client: &ClientState, mut socket: TcpStream) {
    loop {
        let (reply, frame) = {
            let mut q = client.lock();
            while q.frames.is_empty() && q.replies.is_empty() && !q.closed {
                q = client.ready.wait(q).unwrap_or_else(|p| p.into_inner());
            }
            if q.closed {
                return;
            }
            match q.replies.pop_front() {
                Some(r) => (Some(r), None),
                None => (None, q.frames.pop_front()),
            }
        };
        let v = version_index(client.version.load(Ordering::Relaxed));
        let mut ok = true;
        if let Some(r) = reply {
            ok = socket.write_all(&r).is_ok();
        }
        if let Some(f) = frame {
            if client.send_transforms.load(Ordering::Relaxed) {
                ok = ok && socket.write_all(&f.transforms[v]).is_ok();
            }
            if let (true, Some(img)) = (client.send_images.load(Ordering::Relaxed), &f.image[v]) {
                ok = ok && socket.write_all(img).is_ok();
            }
        }
        if !ok {
            client.close();
            return;
        }
    }
}

fn read_loop(shared: &Shared, client: &ClientState, mut socket: TcpStream) {
    let limits = Limits {
        max_body_bytes: shared.config.max_request_bytes,
    };
    let c = &shared.counters;
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        let message = read_raw(&mut socket, &limits).and_then(|(header, body)| {
            if header.version == HEADER_VERSION_2 {
                client.version.store(HEADER_VERSION_2, Ordering::Relaxed);
            }
            Message::decode(&header, &body)
        });
        match message {
            Ok(m) => answer(shared, client, &m),
            Err(e) if e.stream_in_step() => {
                c.messages_skipped.fetch_add(1, Ordering::Relaxed);
            }
            Err(CodecError::Closed) => return,
            Err(CodecError::Io(_)) => return,
            Err(_) => {
                c.clients_dropped_bad_input.fetch_add(1, Ordering::Relaxed);
                return;
            }
        }
    }
}

/// Which stream a `STT_`/`STP_` type names: transforms (true) or images (false).
fn stream_of(type_suffix: &str) -> Option<bool> {
    match type_suffix {
        "TRANS" | "TDATA" => Some(true),
        "IMAGE" => Some(false),
        _ => None,
    }
}

fn answer(shared: &Shared, client: &ClientState, m: &Message) {
    let c = &shared.counters;
    let version = client.version.load(Ordering::Relaxed);
    let ts = Timestamp::now();
    let latest = lock(&shared.latest).clone();
    let replies: Vec<std::result::Result<Vec<u8>, CodecError>> = match &m.content {
        Content::Get(t) if t == "TRANS" => {
            let Some(f) = latest else {
                client.reply_or_skip(status_message(
                    version,
                    &m.device_name,
                    status_code::NOT_READY,
                    "NO_FRAME_YET",
                    "no frame has been streamed yet",
                    ts,
                ));
                c.messages_received.fetch_add(1, Ordering::Relaxed);
                return;
            };
            let mut out = Vec::new();
            let all = m.device_name.is_empty();
            if let (true, Some(p)) = (
                all || m.device_name == PROBE_TO_REFERENCE,
                &f.reference_from_probe,
            ) {
                out.push(transform_message(version, PROBE_TO_REFERENCE, p, ts));
            }
            if all || m.device_name == IMAGE_TO_PROBE {
                out.push(transform_message(
                    version,
                    IMAGE_TO_PROBE,
                    &f.image_to_probe,
                    ts,
                ));
            }
            if out.is_empty() {
                out.push(status_message(
                    version,
                    &m.device_name,
                    status_code::NOT_FOUND,
                    "NOT_FOUND",
                    "no such transform (or the probe is not tracked in the latest frame)",
                    ts,
                ));
            }
            out
        }
        Content::Get(t) if t == "IMAGE" => {
            let image = latest
                .as_ref()
                .filter(|_| m.device_name.is_empty() || m.device_name == IMAGE)
                .map(|f| image_message(version, f, ts));
            match image {
                Some(Ok(Some(bytes))) => vec![Ok(bytes)],
                Some(Err(e)) => vec![Err(e)],
                _ => vec![status_message(
                    version,
                    &m.device_name,
                    status_code::NOT_FOUND,
                    "NOT_FOUND",
                    "no such image (or none placed yet)",
                    ts,
                )],
            }
        }
        Content::Get(t) if t == "STATUS" => vec![status_message(
            version,
            &m.device_name,
            status_code::OK,
            "",
            &format!(
                "lusar streaming: {} frames published",
                c.frames_published.load(Ordering::Relaxed)
            ),
            ts,
        )],
        Content::Start(t, _) | Content::Stop(t) => {
            let on = matches!(m.content, Content::Start(..));
            let done = match stream_of(t) {
                Some(true) => {
                    client.send_transforms.store(on, Ordering::Relaxed);
                    0
                }
                Some(false) => {
                    client.send_images.store(on, Ordering::Relaxed);
                    0
                }
                None => 1,
            };
            let mut rts = Message::new(&m.device_name, ts, Content::Rts(t.clone(), vec![done]));
            rts.version = version;
            vec![rts.encode()]
        }
        _ => {
            c.messages_skipped.fetch_add(1, Ordering::Relaxed);
            return;
        }
    };
    c.messages_received.fetch_add(1, Ordering::Relaxed);
    for r in replies {
        client.reply_or_skip(r);
    }
}

impl ClientState {
    fn reply_or_skip(&self, bytes: std::result::Result<Vec<u8>, CodecError>) {
        // A reply that cannot be encoded (a device name from the client that is valid on the way in is valid on
        // the way out, so this does not happen in practice) is not sent.
        if let Ok(b) = bytes {
            self.reply(b);
        }
    }
}
