//! The server's door: a request head without end is refused (431) without
//! holding more than the limit, a state-changing request from another
//! site's page is refused, the Host guard stays on with `--allow-remote`, a speed that
//! would crash the run thread is refused, a dead run thread fails every
//! command, and concurrent writers of the patch file never lose a write to
//! Save silently.

use anacomp::serve::{Config, Server};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::time::Duration;

fn patch_file(dir: &Path) -> PathBuf {
    let p = dir.join("p.ron");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("patches/damped_oscillator_scaled.ron"),
        &p,
    )
    .unwrap();
    p
}

fn start(patch: Option<PathBuf>, allow_hosts: &[&str]) -> Server {
    Server::start(&Config {
        patch,
        bind: "127.0.0.1:0".parse().unwrap(),
        allow_remote: false,
        allow_hosts: allow_hosts.iter().map(|s| s.to_string()).collect(),
        speed: 20.0,
        sheet: None,
    })
    .unwrap()
}

/// POST `body` to `path` with these extra header lines; the status.
fn post(addr: SocketAddr, host: &str, path: &str, headers: &str, body: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let req = format!(
        "POST {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\n{headers}\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).unwrap();
    let mut raw = String::new();
    let _ = s.read_to_string(&mut raw);
    let code = raw
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (code, raw)
}

#[test]
fn another_sites_page_cannot_change_the_machine() {
    let server = start(None, &[]);
    let addr = server.addr();
    let host = addr.to_string();
    let mode = r#"{"mode": "op"}"#;
    for evil in [
        "Origin: http://evil.example\r\n",
        "Origin: null\r\n",
        "Sec-Fetch-Site: cross-site\r\n",
        &format!("Origin: http://{host}.evil.example\r\n"),
    ] {
        let (code, raw) = post(addr, &host, "/api/control", evil, mode);
        assert_eq!(code, 403, "{evil}: {raw}");
    }
    // the page itself, and a client that is not a browser
    let own = format!("Origin: http://{host}\r\nSec-Fetch-Site: same-origin\r\n");
    assert_eq!(post(addr, &host, "/api/control", &own, mode).0, 200);
    assert_eq!(post(addr, &host, "/api/control", "", mode).0, 200);
    server.stop();
}

#[test]
fn the_host_guard_stays_on_unless_hosts_are_named() {
    let server = start(None, &[]);
    let addr = server.addr();
    let mode = r#"{"mode": "ic"}"#;
    assert_eq!(post(addr, "evil.example", "/api/control", "", mode).0, 403);
    server.stop();
    // a named host is answered (its port added), others still are not
    let server = start(None, &["panel.lan"]);
    let addr = server.addr();
    let named = format!("panel.lan:{}", addr.port());
    assert_eq!(post(addr, &named, "/api/control", "", mode).0, 200);
    assert_eq!(post(addr, "evil.example", "/api/control", "", mode).0, 403);
    server.stop();
}

#[test]
fn a_speed_the_clock_cannot_keep_is_refused() {
    let server = start(None, &[]);
    let addr = server.addr();
    let host = addr.to_string();
    for bad in ["1e-300", "0", "-1", "1e7"] {
        let (code, raw) = post(
            addr,
            &host,
            "/api/control",
            "",
            &format!(r#"{{"speed": {bad}}}"#),
        );
        assert_eq!(code, 400, "{bad}: {raw}");
    }
    // the run thread is alive: a good command still works
    let (code, raw) = post(
        addr,
        &host,
        "/api/control",
        "",
        r#"{"speed": 1, "mode": "op"}"#,
    );
    assert_eq!(code, 200, "{raw}");
    server.stop();
}

/// The resident memory of this process, in bytes (Linux; `None` elsewhere).
fn resident_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

#[test]
fn an_endless_header_is_refused_and_the_server_stays_responsive() {
    let server = start(None, &[]);
    let addr = server.addr();
    let host = addr.to_string();
    let before = resident_bytes();
    // a client that sends header lines without end, as fast as it can:
    // the server answers 431 once the head passes its limit and closes
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.set_write_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(s, "GET / HTTP/1.1\r\nHost: {host}\r\n").unwrap();
    let line = format!("X-Filler: {}\r\n", "a".repeat(1000));
    let mut sent = 0usize;
    // 64 MB at most: far past the limit (16 KiB), so the write fails once
    // the server has closed (a server that buffers it all reads it all)
    while sent < 64 << 20 {
        if s.write_all(line.as_bytes()).is_err() {
            break;
        }
        sent += line.len();
    }
    assert!(
        sent < 64 << 20,
        "the server took all of 64 MB of header lines without closing"
    );
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw);
    let raw = String::from_utf8_lossy(&raw);
    // the answer may be lost to the reset of a connection closed with
    // unread bytes; when it arrives it is 431 and names the limit
    if !raw.is_empty() {
        assert!(raw.starts_with("HTTP/1.1 431"), "{raw}");
        assert!(raw.contains("ANACOMP_MAX_HEAD_BYTES"), "{raw}");
    }
    // the server held at most its limit for it: the process grew by less
    // than a megabyte (on Linux, where it can be read)
    if let (Some(a), Some(b)) = (before, resident_bytes()) {
        assert!(
            b < a + (8 << 20),
            "resident memory grew from {a} to {b} bytes"
        );
    }
    // and it answers the next request
    let (code, raw) = post(addr, &host, "/api/control", "", r#"{"mode": "ic"}"#);
    assert_eq!(code, 200, "{raw}");
    // a head just under the limit is read, one just over is answered 431
    for (filler, want) in [(15_000usize, 200u16), (17_000, 431)] {
        let extra = format!("X-Filler: {}\r\n", "a".repeat(filler));
        let (code, raw) = post(addr, &host, "/api/control", &extra, r#"{"mode": "ic"}"#);
        assert_eq!(code, want, "{filler}: {raw}");
    }
    server.stop();
}

/// Read the server-sent events of a new stream until a `status` whose
/// data contains `want`; how long that took, or `None` within `limit`.
fn status_within(addr: SocketAddr, want: &str, limit: Duration) -> Option<Duration> {
    use std::io::BufRead;
    let start = std::time::Instant::now();
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    write!(s, "GET /api/events HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut r = std::io::BufReader::new(s);
    let (mut line, mut name) = (String::new(), String::new());
    while start.elapsed() < limit {
        line.clear();
        match r.read_line(&mut line) {
            Ok(0) => return None,
            Ok(_) => {}
            Err(_) => continue, // the read timeout: look at the clock
        }
        if let Some(n) = line.trim_end().strip_prefix("event: ") {
            name = n.to_string();
        } else if line.starts_with("data: ") && name == "status" && line.contains(want) {
            return Some(start.elapsed());
        }
    }
    None
}

#[test]
fn a_command_is_obeyed_at_once_at_the_slowest_speed() {
    // at a millionth of real time the next sample is due hours away: the
    // run thread waits for it on the command channel, so HOLD, IC and the
    // server's stop are obeyed at once (they waited for hours before)
    let server = start(None, &[]);
    let addr = server.addr();
    let host = addr.to_string();
    let control = |b: &str| post(addr, &host, "/api/control", "", b);
    assert_eq!(control(r#"{"mode": "op"}"#).0, 200);
    assert!(status_within(addr, r#""mode":"op""#, Duration::from_secs(5)).is_some());
    assert_eq!(control(r#"{"speed": 1e-6}"#).0, 200);
    // let the run thread reach its wait for the next sample
    std::thread::sleep(Duration::from_millis(200));
    let sent = std::time::Instant::now();
    assert_eq!(control(r#"{"mode": "hold"}"#).0, 200);
    // obeyed within a fraction of a second (the engine publishes the new
    // mode as it takes the command; 2 s leaves room for a loaded machine)
    let took = status_within(addr, r#""mode":"hold""#, Duration::from_secs(2));
    assert!(
        took.is_some(),
        "HOLD was not obeyed within 2 s at speed 1e-6"
    );
    assert_eq!(control(r#"{"mode": "op"}"#).0, 200);
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(control(r#"{"mode": "ic"}"#).0, 200);
    assert!(
        status_within(addr, r#""mode":"ic""#, Duration::from_secs(2)).is_some(),
        "IC was not obeyed within 2 s at speed 1e-6"
    );
    assert_eq!(control(r#"{"mode": "op"}"#).0, 200);
    std::thread::sleep(Duration::from_millis(200));
    // and the server stops at once: `stop` joins the run thread
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        server.stop();
        let _ = tx.send(());
    });
    assert!(
        rx.recv_timeout(Duration::from_secs(5)).is_ok(),
        "the server did not stop within 5 s at speed 1e-6"
    );
    assert!(sent.elapsed() < Duration::from_secs(10));
}

#[test]
fn save_never_loses_a_concurrent_write_silently() {
    // Rounds of a race: the page saves again and again while an edit
    // (`anacomp set`, which locks the file as Save does) rewrites the file
    // once, at a moment of its own. Once that write is on disk the page's copy is stale, so
    // every later Save must be refused (409) and the file must end with the
    // writer's text. A check-then-rename Save (compare, write the temporary
    // file, rename) loses the write that lands between its comparison and
    // its rename, answers 200, and the file ends with the page's text.
    let d = tempfile::tempdir().unwrap();
    let file = patch_file(d.path());
    let server = start(Some(file.clone()), &[]);
    let addr = server.addr();
    let host = addr.to_string();
    let original = std::fs::read_to_string(&file).unwrap();
    let edit = r#"{"id": "P_DAMP", "field": "setting", "value": 0.3}"#;
    assert_eq!(post(addr, &host, "/api/set", "", edit).0, 200);
    let (mut won, mut refused) = (0, 0);
    for round in 0..60 {
        let written = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let saver = {
            let (written, host) = (written.clone(), host.clone());
            std::thread::spawn(move || {
                // (whether the write was on disk when the Save was sent, its answer)
                let mut codes = Vec::new();
                loop {
                    let after = written.load(std::sync::atomic::Ordering::SeqCst);
                    let (code, raw) = post(addr, &host, "/api/save", "", "{}");
                    assert!(code == 200 || code == 409, "{raw}");
                    codes.push((after, code));
                    if after {
                        return codes;
                    }
                }
            })
        };
        // a moment of the writer's own, spread over a few saves
        std::thread::sleep(Duration::from_micros(300 + 137 * (round % 23)));
        let mine = original.replace("Damped", &format!("Damped (rewritten {round})"));
        // the write of an `anacomp set` (the file locked from its read to
        // its rename, as every anacomp edit takes it), made again when it
        // is refused, as its user would
        loop {
            // a lock it could not take while the page kept saving is
            // refused in words, and tried again, as its user would
            let Ok(held) = anacomp::patch::fsio::Locked::open(&file) else {
                continue;
            };
            match held.replace(mine.as_bytes()) {
                Ok(()) => break,
                Err(e) if anacomp::patch::fsio::is_conflict(&e) => continue,
                Err(e) => panic!("{e}"),
            }
        }
        written.store(true, std::sync::atomic::Ordering::SeqCst);
        let codes = saver.join().unwrap();
        won += codes.iter().filter(|c| c.1 == 200).count();
        refused += codes.iter().filter(|c| c.1 == 409).count();
        assert_eq!(
            std::fs::read_to_string(&file).unwrap(),
            mine,
            "round {round}: the edit's write was lost to a Save that answered 200 (saves: {codes:?})"
        );
        // a Save sent once the write was on disk is refused
        assert_eq!(codes.last(), Some(&(true, 409)), "round {round}: {codes:?}");
        // take the writer's text, keeping the page's edit, for the next round
        let (code, raw) = post(addr, &host, "/api/reload", "", r#"{"keep_edits": true}"#);
        assert_eq!(code, 200, "{raw}");
    }
    // both outcomes were seen: the race was run, not avoided
    assert!(won > 0 && refused > 0, "{won} saves won, {refused} refused");
    server.stop();
}

/// The body of an HTTP answer (after the blank line), chunked or not.
fn body(raw: &str) -> &str {
    raw.split_once("\r\n\r\n").map_or("", |(_, b)| b)
}

/// A child process killed when dropped, even when the test fails.
struct Killed(std::process::Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn a_dead_engine_fails_every_command_with_a_message() {
    // `anacomp serve` with the test hook: its run thread is dead before the
    // address is printed (no wait needed, none would be sound)
    let d = tempfile::tempdir().unwrap();
    let p = patch_file(d.path());
    let mut child = Killed(
        std::process::Command::new(env!("CARGO_BIN_EXE_anacomp"))
            .args(["serve", p.to_str().unwrap(), "--port", "0"])
            .env("ANACOMP_TEST_DEAD_ENGINE", "1")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    );
    // "anacomp serve: http://127.0.0.1:PORT/  (Ctrl-C to stop)"
    let mut line = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.0.stdout.take().unwrap()),
        &mut line,
    )
    .unwrap();
    let addr: SocketAddr = line
        .split("http://")
        .nth(1)
        .and_then(|r| r.split('/').next())
        .and_then(|a| a.parse().ok())
        .unwrap_or_else(|| panic!("no address in {line:?}"));
    let host = addr.to_string();
    let requests = [
        ("/api/control", r#"{"mode": "op"}"#),
        ("/api/control", r#"{"speed": 2}"#),
        (
            "/api/set",
            r#"{"id": "P_DAMP", "field": "setting", "value": 0.5}"#,
        ),
        ("/api/reload", r#"{"keep_edits": false}"#),
    ];
    let answers: Vec<(u16, String)> = requests
        .iter()
        .map(|(path, b)| post(addr, &host, path, "", b))
        .collect();
    drop(child);
    for ((path, b), (code, raw)) in requests.iter().zip(&answers) {
        assert_eq!(*code, 500, "{path} {b}: {raw}");
        assert!(body(raw).contains("the run thread has stopped"), "{raw}");
        assert!(!raw.contains(r#""ok":true"#), "{raw}");
    }
}
