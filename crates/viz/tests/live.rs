//! The live view: a WebSocket client on 127.0.0.1 completes the Foxglove handshake, is counted, and is told about
//! the replay's three topics; a recording made through the live view is the same file as one made without.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use human::Target;
use task::{Action, PoseMode, Scene, SceneSpec, TaskConfig};
use viz::replay::{
    BODY_POINTS_TOPIC, LiveView, SCENE_TOPIC, TF_TOPIC, record_rollout, record_rollout_live,
};

/// Opens a WebSocket connection (Foxglove subprotocol) to 127.0.0.1:`port` and returns the stream after the
/// server's 101 response.
fn connect(port: u16) -> BufReader<TcpStream> {
    let mut stream = TcpStream::connect(("127.0.0.1", port)).expect("the server accepts");
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    write!(
        stream,
        "GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
    )
    .unwrap();
    let mut reader = BufReader::new(stream);
    let mut status = String::new();
    reader.read_line(&mut status).unwrap();
    assert!(status.starts_with("HTTP/1.1 101"), "{status}");
    loop {
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        if line == "\r\n" {
            break;
        }
    }
    reader
}

/// Reads one unmasked server frame: (opcode, payload).
fn read_frame(reader: &mut BufReader<TcpStream>) -> (u8, Vec<u8>) {
    let mut head = [0u8; 2];
    reader.read_exact(&mut head).unwrap();
    let length = match head[1] & 0x7F {
        126 => {
            let mut b = [0u8; 2];
            reader.read_exact(&mut b).unwrap();
            u64::from(u16::from_be_bytes(b))
        }
        127 => {
            let mut b = [0u8; 8];
            reader.read_exact(&mut b).unwrap();
            u64::from_be_bytes(b)
        }
        n => u64::from(n),
    };
    let mut payload = vec![0u8; length as usize];
    reader.read_exact(&mut payload).unwrap();
    (head[0] & 0x0F, payload)
}

fn tiny_scene() -> Scene {
    let mut c = TaskConfig::default();
    c.grid.n_x = 12;
    c.grid.n_y = 16;
    c.physics.substeps = 2;
    c.blanket.drop_duration_s = 0.3;
    c.blanket.settle_max_s = 0.0;
    c.rollout.lift_height_m = 0.1;
    c.rollout.hold_steps = 5;
    c.rollout.settle_steps = 10;
    let spec = SceneSpec {
        target: Target::LowerLegs,
        pose: PoseMode::Nominal,
        vary_blanket: false,
        vary_body: false,
    };
    Scene::build(&c, spec, 3).expect("the tiny scene builds")
}

#[test]
fn a_local_client_is_greeted_counted_and_told_the_replay_topics() {
    let live = LiveView::start("127.0.0.1", 0).expect("binds a free port");
    assert_ne!(live.port(), 0);
    assert!(
        live.app_url()
            .contains(&format!("127.0.0.1%3A{}", live.port()))
            || live
                .app_url()
                .contains(&format!("127.0.0.1:{}", live.port())),
        "{}",
        live.app_url()
    );
    let mut reader = connect(live.port());
    assert!(live.wait_for_client(Duration::from_secs(20)));
    assert_eq!(live.client_count(), 1);
    // Text frames until the advertisement of the three topics (created with the server, before any frame).
    let mut texts = String::new();
    for _ in 0..10 {
        let (opcode, payload) = read_frame(&mut reader);
        if opcode == 1 {
            texts += &String::from_utf8_lossy(&payload);
        }
        if texts.contains("\"advertise\"") {
            break;
        }
    }
    assert!(texts.contains("\"serverInfo\""), "{texts}");
    for topic in [TF_TOPIC, SCENE_TOPIC, BODY_POINTS_TOPIC] {
        assert!(
            texts.contains(&format!("\"{topic}\"")),
            "{topic} in {texts}"
        );
    }
    // Recording through the live view gives the same file as recording without it.
    let scene = tiny_scene();
    let action = Action::new([0.0, 0.5, 0.0, 0.2]).unwrap();
    let (_, streamed) = record_rollout_live(&scene, &action, &live).unwrap();
    let (_, plain) = record_rollout(&scene, &action).unwrap();
    assert_eq!(streamed.mcap, plain.mcap);
}
