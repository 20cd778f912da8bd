//! A viewer of the live view, written from the Foxglove WebSocket protocol's specification: it
//! connects (retrying until the server listens), subscribes to every channel advertised and
//! counts the messages of each; `stall` makes it stop reading once subscribed (a viewer that
//! lags without end, to show that it drops for itself). The jitter bench measures the loop
//! with one of these subscribed; the tests use it as the lagging viewer.

use std::collections::BTreeMap;
use std::io::ErrorKind;
use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// The protocol's subprotocols, as the protocol's own client and the Foxglove SDK name them.
pub const SUBPROTOCOLS: &str = "foxglove.websocket.v1, foxglove.sdk.v1";

/// What a viewer received.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Received {
    /// It connected and subscribed.
    pub subscribed: bool,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
}

/// A viewer running on its own thread.
pub struct Viewer {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Received>,
}

impl Viewer {
    /// Connect to `url` (`ws://ADDR:PORT`) within `connect_within`, subscribe to everything.
    pub fn spawn(url: &str, stall: bool, connect_within: Duration) -> Viewer {
        let stop = Arc::new(AtomicBool::new(false));
        let (url, s2) = (url.to_string(), stop.clone());
        let thread = std::thread::spawn(move || watch(&url, stall, connect_within, &s2));
        Viewer { stop, thread }
    }

    /// Stop watching and say what was received.
    pub fn finish(self) -> Received {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap_or_default()
    }
}

type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

fn connect(url: &str, within: Duration, stop: &AtomicBool) -> Option<Socket> {
    let t0 = Instant::now();
    while t0.elapsed() < within && !stop.load(Ordering::Relaxed) {
        let mut req = url.into_client_request().ok()?;
        req.headers_mut().insert(
            "sec-websocket-protocol",
            SUBPROTOCOLS.parse().expect("a valid header value"),
        );
        if let Ok((ws, _)) = tungstenite::connect(req) {
            if let MaybeTlsStream::Plain(s) = ws.get_ref() {
                let _ = s.set_read_timeout(Some(Duration::from_millis(50)));
            }
            return Some(ws);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

fn watch(url: &str, stall: bool, within: Duration, stop: &AtomicBool) -> Received {
    let mut got = Received::default();
    let Some(mut ws) = connect(url, within, stop) else {
        return got;
    };
    let mut topics: BTreeMap<u32, String> = BTreeMap::new();
    let mut next_sub = 0u32;
    while !stop.load(Ordering::Relaxed) {
        if stall && got.subscribed {
            // a viewer that stops reading: its socket fills, the server drops for it alone
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        match ws.read() {
            Ok(Message::Text(t)) => {
                let Ok(v) = serde_json::from_str::<serde_json::Value>(t.as_str()) else {
                    continue;
                };
                if v["op"] != "advertise" {
                    continue;
                }
                let mut subs = Vec::new();
                for c in v["channels"].as_array().into_iter().flatten() {
                    let (Some(id), Some(topic)) = (c["id"].as_u64(), c["topic"].as_str()) else {
                        continue;
                    };
                    topics.insert(next_sub, topic.to_string());
                    got.messages.entry(topic.to_string()).or_insert(0);
                    subs.push(serde_json::json!({"id": next_sub, "channelId": id}));
                    next_sub += 1;
                }
                let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                if ws.send(Message::text(msg.to_string())).is_ok() {
                    got.subscribed = true;
                }
            }
            // message data: opcode 1, subscription id (u32 LE), log time (u64 LE), payload
            Ok(Message::Binary(b)) if b.len() >= 13 && b[0] == 1 => {
                let sub = u32::from_le_bytes([b[1], b[2], b[3], b[4]]);
                if let Some(t) = topics.get(&sub) {
                    *got.messages.entry(t.clone()).or_insert(0) += 1;
                }
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(_) => break,
        }
    }
    got
}
