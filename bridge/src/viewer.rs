//! A minimal Foxglove WebSocket viewer: connects, subscribes to every
//! channel the server advertises and counts what arrives. The benchmark
//! runs it against the bridge to measure the fleet with a viewer
//! connected (`fleet-bridge view`).

use std::collections::HashMap;
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// The subprotocol the SDK's server negotiates.
pub const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// Watches `addr` for `secs` seconds (or until the server goes away);
/// returns the number of data messages received.
pub fn watch(addr: &str, secs: f64) -> Result<u64, String> {
    use tungstenite::client::IntoClientRequest;
    let mut req = format!("ws://{addr}")
        .into_client_request()
        .map_err(|e| format!("{addr}: {e}"))?;
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        SUBPROTOCOL.parse().expect("a valid header value"),
    );
    let stream = TcpStream::connect(addr).map_err(|e| format!("{addr}: {e}"))?;
    stream
        .set_read_timeout(Some(Duration::from_millis(200)))
        .map_err(|e| e.to_string())?;
    let (mut ws, _) = tungstenite::client(req, stream).map_err(|e| format!("{addr}: {e}"))?;
    let end = Instant::now() + Duration::from_secs_f64(secs.max(0.0));
    let mut subscribed: HashMap<u64, u32> = HashMap::new();
    let mut n = 0u64;
    while Instant::now() < end {
        match ws.read() {
            Ok(tungstenite::Message::Text(t)) => {
                let Ok(v) = serde_json::from_str::<serde_json::Value>(t.as_str()) else {
                    continue;
                };
                if let Some(retry) = refused_subscription(&v, &subscribed) {
                    // The server sends an advertisement before it records
                    // the channel as advertised to this client; a
                    // subscription that came in between is refused, and
                    // asked again (the channel is known by now).
                    ws.send(tungstenite::Message::Text(retry.to_string().into()))
                        .map_err(|e| e.to_string())?;
                    continue;
                }
                if v["op"] != "advertise" {
                    continue;
                }
                let mut subs = Vec::new();
                for c in v["channels"].as_array().into_iter().flatten() {
                    if let Some(id) = c["id"].as_u64() {
                        let sub = subscribed.len() as u32 + 1;
                        subscribed.entry(id).or_insert_with(|| {
                            subs.push(serde_json::json!({"id": sub, "channelId": id}));
                            sub
                        });
                    }
                }
                if !subs.is_empty() {
                    let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                    ws.send(tungstenite::Message::Text(msg.to_string().into()))
                        .map_err(|e| e.to_string())?;
                }
            }
            Ok(tungstenite::Message::Binary(b)) if b.first() == Some(&1) => n += 1,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => break,
        }
    }
    Ok(n)
}

/// The subscribe message to send again if `v` is the server's refusal of
/// a subscription this viewer made (`Unknown channel ID: N`, for a
/// channel N it subscribed to).
pub fn refused_subscription(
    v: &serde_json::Value,
    subscribed: &HashMap<u64, u32>,
) -> Option<serde_json::Value> {
    if v["op"] != "status" {
        return None;
    }
    let id: u64 = v["message"]
        .as_str()?
        .strip_prefix("Unknown channel ID: ")?
        .trim()
        .parse()
        .ok()?;
    let sub = subscribed.get(&id)?;
    Some(serde_json::json!({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": id}]}))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_subscription_is_asked_again_once_known() {
        let subscribed = HashMap::from([(1u64, 7u32)]);
        let refusal =
            serde_json::json!({"op": "status", "level": 2, "message": "Unknown channel ID: 1"});
        let again = refused_subscription(&refusal, &subscribed).expect("asked again");
        assert_eq!(again["subscriptions"][0]["channelId"], 1);
        assert_eq!(again["subscriptions"][0]["id"], 7);
        // Not ours, not a refusal, or not a status: nothing to send.
        let other =
            serde_json::json!({"op": "status", "level": 2, "message": "Unknown channel ID: 9"});
        assert!(refused_subscription(&other, &subscribed).is_none());
        let info = serde_json::json!({"op": "status", "level": 0, "message": "hello"});
        assert!(refused_subscription(&info, &subscribed).is_none());
        let adv = serde_json::json!({"op": "advertise", "channels": []});
        assert!(refused_subscription(&adv, &subscribed).is_none());
    }
}
