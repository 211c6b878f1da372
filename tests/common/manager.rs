//! A stand-in for the service manager: a Unix datagram socket bound as `NOTIFY_SOCKET`, which
//! keeps every line of every datagram with its arrival time.

use std::os::unix::net::UnixDatagram;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// What the "service manager" received: each line of each datagram, with its arrival time.
#[derive(Clone, Default)]
pub struct Manager {
    got: Arc<Mutex<Vec<(Instant, String)>>>,
}

impl Manager {
    pub fn bind(path: &Path) -> Self {
        let sock = UnixDatagram::bind(path).expect("bind the notify socket");
        sock.set_read_timeout(Some(Duration::from_millis(100)))
            .expect("timeout");
        let m = Manager::default();
        let got = Arc::clone(&m.got);
        std::thread::spawn(move || {
            let mut buf = vec![0u8; 4096];
            // Ends with the test process; a closed socket ends it earlier.
            loop {
                match sock.recv(&mut buf) {
                    Ok(n) => {
                        let at = Instant::now();
                        let text = String::from_utf8_lossy(&buf[..n]).into_owned();
                        let mut g = got.lock().expect("lock");
                        for line in text.lines().filter(|l| !l.is_empty()) {
                            g.push((at, line.to_owned()));
                        }
                    }
                    Err(e)
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                        ) => {}
                    Err(_) => return,
                }
            }
        });
        m
    }

    pub fn messages(&self) -> Vec<(Instant, String)> {
        self.got.lock().expect("lock").clone()
    }

    pub fn lines(&self) -> Vec<String> {
        self.messages().into_iter().map(|(_, l)| l).collect()
    }

    pub fn first(&self, pred: impl Fn(&str) -> bool) -> Option<(usize, Instant)> {
        self.messages()
            .iter()
            .enumerate()
            .find(|(_, (_, l))| pred(l))
            .map(|(i, (t, _))| (i, *t))
    }

    pub fn wait_for(&self, what: &str, pred: impl Fn(&str) -> bool, limit: Duration) -> Instant {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            if let Some((_, t)) = self.first(&pred) {
                return t;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!("no {what} within {limit:?}; got {:?}", self.lines());
    }
}
