//! The server with several clients at once: well-behaved ones receive every frame while another sends garbage,
//! one disconnects in the middle of a message and one sends an oversized message; queries; the client cap.

mod common;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use common::{frame, receive_frames};
use lusar_ar::igtl::message::status_code;
use lusar_ar::igtl::{Content, HEADER_VERSION_2, Message, Timestamp, Transform};
use lusar_ar::{Client, Server, ServerConfig};

fn config() -> ServerConfig {
    ServerConfig {
        addr: SocketAddr::from(([127, 0, 0, 1], 0)),
        // Deep enough that a receiver descheduled for a moment on a busy 2-core machine loses nothing.
        queue_frames: 64,
        ..ServerConfig::default()
    }
}

const FRAMES: usize = 60;

#[test]
fn good_clients_receive_every_frame_while_others_misbehave() {
    let server = Server::bind(config()).unwrap();
    let addr = server.local_addr();
    let receivers: Vec<_> = (0..4)
        .map(|_| std::thread::spawn(move || receive_frames(addr, FRAMES)))
        .collect();
    // The receivers are connected before the misbehaving clients start (the server counts every client: a later
    // wait could return with one of them counted and a receiver still connecting, which would miss frame 0).
    assert!(server.wait_for_clients(4, Duration::from_secs(10)));
    // Garbage: an HTTP request, then random-looking bytes.
    let garbage = std::thread::spawn(move || {
        let mut s = TcpStream::connect(addr).unwrap();
        let _ = s.write_all(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n");
        let _ = s.write_all(&[0xA5u8; 4096]);
        let mut sink = Vec::new();
        let _ = s.read_to_end(&mut sink);
    });
    // Half a header, then gone.
    let half = std::thread::spawn(move || {
        let mut s = TcpStream::connect(addr).unwrap();
        let m = Message::new("x", Timestamp(0), Content::Get("STATUS".into()));
        let bytes = m.encode().unwrap();
        s.write_all(&bytes[..30]).unwrap();
    });
    // A message claiming a 1 GiB body.
    let oversized = std::thread::spawn(move || {
        let mut s = TcpStream::connect(addr).unwrap();
        let m = Message::new("x", Timestamp(0), Content::Other("IMAGE".into(), vec![]));
        let mut bytes = m.encode().unwrap();
        bytes[42..50].copy_from_slice(&(1u64 << 30).to_be_bytes());
        let _ = s.write_all(&bytes);
        let _ = s.write_all(&[0u8; 1000]);
    });
    for i in 0..FRAMES {
        server.publish(frame(i, 64, 48)).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    for r in receivers {
        let got = r.join().unwrap();
        assert_eq!(got.images, FRAMES, "{got:?}");
        assert_eq!(got.image_to_probe, FRAMES);
        assert_eq!(got.probe_frames, (0..FRAMES).collect::<Vec<_>>());
    }
    garbage.join().unwrap();
    half.join().unwrap();
    oversized.join().unwrap();
    let stats = server.stats();
    assert_eq!(stats.frames_published, FRAMES as u64);
    assert_eq!(stats.frames_dropped, 0, "{stats:?}");
    assert!(stats.clients_dropped_bad_input >= 2, "{stats:?}");
    server.shutdown();
}

fn next_non_frame(client: &mut Client) -> Message {
    loop {
        let m = client.receive().unwrap();
        if !matches!(m.content, Content::Transform(_) | Content::Image(_)) {
            return m;
        }
    }
}

#[test]
fn queries_streaming_control_and_versions() {
    let server = Server::bind(config()).unwrap();
    let mut client = Client::connect(server.local_addr(), Duration::from_secs(5)).unwrap();
    client
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    assert!(server.wait_for_clients(1, Duration::from_secs(5)));
    // Nothing published yet: GET_TRANS says not ready.
    client.query(Content::Get("TRANS".into()), "").unwrap();
    let Content::Status(s) = client.receive().unwrap().content else {
        panic!()
    };
    assert_eq!(s.code, status_code::NOT_READY);
    // Stop both streams, publish, then ask.
    client.query(Content::Stop("TDATA".into()), "").unwrap();
    client.query(Content::Stop("IMAGE".into()), "").unwrap();
    for _ in 0..2 {
        let m = client.receive().unwrap();
        assert!(
            matches!(&m.content, Content::Rts(_, b) if b == &[0]),
            "{m:?}"
        );
    }
    server.publish(frame(7, 16, 8)).unwrap();
    client
        .query(Content::Get("TRANS".into()), "ProbeToReference")
        .unwrap();
    let m = client.receive().unwrap();
    let Content::Transform(t) = m.content else {
        panic!("{m:?}")
    };
    assert_eq!(m.device_name, "ProbeToReference");
    assert_eq!(t.matrix()[(0, 3)], 7.0);
    client.query(Content::Get("IMAGE".into()), "").unwrap();
    let Content::Image(img) = client.receive().unwrap().content else {
        panic!()
    };
    assert_eq!(img.size, [16, 8, 1]);
    client.query(Content::Get("STATUS".into()), "").unwrap();
    let Content::Status(s) = client.receive().unwrap().content else {
        panic!()
    };
    assert_eq!(s.code, status_code::OK);
    // Unknown types are skipped (no answer); an unknown stream is refused with RTS status 1.
    client
        .send(&Message::new(
            "p",
            Timestamp(0),
            Content::Other("POINT".into(), vec![1, 2, 3]),
        ))
        .unwrap();
    client
        .send(&Message::new(
            "t",
            Timestamp(0),
            Content::Transform(Transform::from_matrix(&nalgebra::Matrix4::identity())),
        ))
        .unwrap();
    client
        .query(Content::Start("POINT".into(), vec![]), "")
        .unwrap();
    let m = client.receive().unwrap();
    assert!(
        matches!(&m.content, Content::Rts(t, b) if t == "POINT" && b == &[1]),
        "{m:?}"
    );
    // A v3 query switches the client to header version 2; streaming on again.
    client.set_version(HEADER_VERSION_2);
    client
        .query(Content::Start("IMAGE".into(), vec![]), "")
        .unwrap();
    let m = next_non_frame(&mut client);
    assert_eq!(m.version, HEADER_VERSION_2);
    server.publish(frame(8, 16, 8)).unwrap();
    let m = client.receive().unwrap();
    assert!(matches!(m.content, Content::Image(_)), "{m:?}");
    assert_eq!(m.version, HEADER_VERSION_2);
    assert!(server.stats().messages_skipped >= 2);
    // A not-tracked frame: a STATUS in place of ProbeToReference, then ImageToProbe, and no IMAGE.
    client
        .query(Content::Start("TDATA".into(), vec![]), "")
        .unwrap();
    let _ = next_non_frame(&mut client);
    let mut untracked = frame(9, 16, 8);
    untracked.reference_from_probe = None;
    server.publish(untracked).unwrap();
    let m = client.receive().unwrap();
    assert!(
        matches!(&m.content, Content::Status(s) if s.code == status_code::NOT_READY),
        "{m:?}"
    );
    let m = client.receive().unwrap();
    assert_eq!(m.device_name, "ImageToProbe");
    assert_eq!(
        m.metadata,
        vec![("TransformStatus".to_string(), "OK".to_string())]
    );
    server.shutdown();
}

#[test]
fn clients_over_the_cap_are_told_and_closed() {
    let server = Server::bind(ServerConfig {
        max_clients: 2,
        ..config()
    })
    .unwrap();
    let a = Client::connect(server.local_addr(), Duration::from_secs(5)).unwrap();
    let b = Client::connect(server.local_addr(), Duration::from_secs(5)).unwrap();
    assert!(server.wait_for_clients(2, Duration::from_secs(5)));
    let mut c = Client::connect(server.local_addr(), Duration::from_secs(5)).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let m = c.receive().unwrap();
    assert!(
        matches!(&m.content, Content::Status(s) if s.code == status_code::BUSY),
        "{m:?}"
    );
    assert!(c.receive().is_err());
    assert_eq!(server.stats().clients_refused, 1);
    // One leaves: a newcomer is served.
    a.close();
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while server.client_count() > 1 && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(server.client_count(), 1);
    let _d = Client::connect(server.local_addr(), Duration::from_secs(5)).unwrap();
    assert!(server.wait_for_clients(2, Duration::from_secs(5)));
    b.close();
    server.shutdown();
}

#[test]
fn a_slow_client_loses_its_oldest_frames_only() {
    let server = Server::bind(ServerConfig {
        queue_frames: 4,
        ..config()
    })
    .unwrap();
    let addr = server.local_addr();
    // Connected but never reading: its socket buffers fill, then its queue drops the oldest.
    let _stalled = TcpStream::connect(addr).unwrap();
    // 80 frames of 640 x 480 (25 MB) overflow the loopback socket buffers of the stalled client.
    let good = std::thread::spawn(move || receive_frames(addr, 80));
    assert!(server.wait_for_clients(2, Duration::from_secs(5)));
    for i in 0..80 {
        server.publish(frame(i, 640, 480)).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let got = good.join().unwrap();
    assert_eq!(got.images, 80, "{got:?}");
    assert!(server.stats().frames_dropped > 0, "{:?}", server.stats());
    server.shutdown();
}
