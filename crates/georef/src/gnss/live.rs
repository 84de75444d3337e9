//! A GNSS track that arrives while the platform drives: NMEA 0183 sentences over UDP or TCP
//! ([`NmeaReceiver`]) and the track they give so far ([`OnlineNmea`]).
//!
//! ## Receiving
//! `udp://HOST:PORT` binds a UDP socket: every datagram holds one or more sentences (one per
//! line; a datagram without a line end is one sentence). `tcp://HOST:PORT` listens and reads
//! lines from every connection accepted (a receiver such as a GNSS base's NTRIP-less serial-to-
//! TCP bridge connects to it). One thread per socket or connection only splits lines and queues
//! them with their receive time (Unix UTC); [`NmeaReceiver::drain`] takes them. Only sentences
//! with a valid checksum (when they carry one) are handed on, so that a log of the lines handed
//! on reads back with [`super::nmea::parse`]; the others are counted (`rejected`).
//!
//! ## The track so far
//! [`OnlineNmea`] dates GGA fixes as the file reader ([`super::nmea`]) does — the date of the
//! latest RMC (next/previous day across midnight), an RMC of the same second right after a GGA
//! dates it — but one sentence at a time: a GGA that comes before any RMC waits for the first RMC
//! or for [`OnlineNmea::set_anchor`] (a Unix time of the LiDAR data, as [`super::load_track`]
//! dates time-of-day tracks). Positions go to UTM in the configured zone or the first fix's.
//! Samples whose time is not after the latest one are dropped (counted); only the last
//! `window_s` seconds of samples are kept, so memory is bounded over hours.

use super::{GnssConfig, NmeaHeight};
use crate::error::{Error, Result};
use crate::time::{DAY_S, resolve_day_times};
use crate::track::{Track, TrackReport};
use crate::utm::{UtmZone, to_utm};
use pointcloud::nmea::{checksum, parse_coord, parse_ddmmyy, parse_hhmmss};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often blocked reads look at the halt flag.
const POLL: Duration = Duration::from_millis(50);
/// Lines the queue between the receive threads and the reader holds.
const QUEUE_LINES: usize = 1 << 16;
/// Longest line accepted [bytes] (NMEA allows 82).
const MAX_LINE: usize = 4096;

/// Where the NMEA sentences come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NmeaInput {
    /// Datagrams to this address.
    Udp(SocketAddr),
    /// Lines over TCP connections to this address.
    Tcp(SocketAddr),
    /// A file read at the start.
    File(PathBuf),
}

impl NmeaInput {
    /// Parses `udp://HOST:PORT`, `tcp://HOST:PORT` or a file path.
    pub fn parse(s: &str) -> Result<NmeaInput> {
        let addr = |a: &str| -> Result<SocketAddr> {
            a.to_socket_addrs()
                .ok()
                .and_then(|mut it| it.next())
                .ok_or_else(|| Error::Config(format!("{s:?}: expected HOST:PORT after the scheme")))
        };
        if let Some(a) = s.strip_prefix("udp://") {
            Ok(NmeaInput::Udp(addr(a)?))
        } else if let Some(a) = s.strip_prefix("tcp://") {
            Ok(NmeaInput::Tcp(addr(a)?))
        } else if s.contains("://") {
            Err(Error::Config(format!(
                "{s:?}: expected udp://HOST:PORT, tcp://HOST:PORT or a file"
            )))
        } else {
            Ok(NmeaInput::File(PathBuf::from(s)))
        }
    }
}

/// What an [`NmeaReceiver`] counted.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NmeaCounts {
    /// Datagrams (UDP) or connections (TCP) received.
    pub datagrams: u64,
    /// Bytes received.
    pub bytes: u64,
    /// Sentences handed on.
    pub sentences: u64,
    /// Lines dropped: a bad checksum, not a sentence, or longer than 4096 bytes.
    pub rejected: u64,
}

/// One sentence and when it arrived.
#[derive(Debug, Clone, PartialEq)]
pub struct Sentence {
    /// Receive time [Unix UTC s].
    pub unix_s: f64,
    /// The sentence from its `$`, without the line end.
    pub text: String,
}

#[derive(Default)]
struct Shared {
    counts: Mutex<NmeaCounts>,
}

/// NMEA sentences received on a UDP or TCP socket (see the module docs).
pub struct NmeaReceiver {
    /// The bound address (the port the OS chose for port 0).
    pub local_addr: SocketAddr,
    rx: Receiver<Sentence>,
    halt: Arc<AtomicBool>,
    shared: Arc<Shared>,
    threads: Arc<Mutex<Vec<JoinHandle<()>>>>,
}

fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(f64::NAN, |d| d.as_secs_f64())
}

/// The sentence of a received line: from its `$`, trimmed, checksum checked; `None` to reject.
pub fn accept_line(line: &[u8]) -> Option<String> {
    if line.len() > MAX_LINE {
        return None;
    }
    let s = std::str::from_utf8(line).ok()?;
    let s = &s[s.find('$')?..];
    let s = s.trim_end();
    if s.len() < 2 {
        return None;
    }
    if let Some((body, sum)) = s[1..].split_once('*') {
        let got = u8::from_str_radix(sum.trim(), 16).ok()?;
        if got != checksum(body) {
            return None;
        }
    }
    Some(s.to_string())
}

/// Splits `buf` into lines (a last piece without a line end is a line too) and queues the
/// accepted ones.
fn hand_on(buf: &[u8], tx: &SyncSender<Sentence>, shared: &Shared) -> bool {
    let t = unix_now();
    let mut ok = true;
    for line in buf.split(|&b| b == b'\n') {
        if line.iter().all(|b| b.is_ascii_whitespace()) {
            continue;
        }
        match accept_line(line) {
            Some(text) => {
                if let Ok(mut c) = shared.counts.lock() {
                    c.sentences += 1;
                }
                ok &= tx.send(Sentence { unix_s: t, text }).is_ok();
            }
            None => {
                if let Ok(mut c) = shared.counts.lock() {
                    c.rejected += 1;
                }
            }
        }
    }
    ok
}

fn io_err(addr: &SocketAddr, e: std::io::Error) -> Error {
    Error::io(format!("nmea://{addr}"), e)
}

impl NmeaReceiver {
    /// Binds `input` (UDP or TCP; `Error::Config` for a file) and starts receiving.
    pub fn bind(input: &NmeaInput) -> Result<NmeaReceiver> {
        let (tx, rx) = std::sync::mpsc::sync_channel(QUEUE_LINES);
        let halt = Arc::new(AtomicBool::new(false));
        let shared = Arc::new(Shared::default());
        let threads = Arc::new(Mutex::new(Vec::new()));
        let local_addr = match input {
            NmeaInput::File(p) => {
                return Err(Error::Config(format!(
                    "{}: a file is read, not received",
                    p.display()
                )));
            }
            NmeaInput::Udp(addr) => {
                let sock = UdpSocket::bind(addr).map_err(|e| io_err(addr, e))?;
                sock.set_read_timeout(Some(POLL))
                    .map_err(|e| io_err(addr, e))?;
                let local = sock.local_addr().map_err(|e| io_err(addr, e))?;
                let (halt, shared) = (halt.clone(), shared.clone());
                let h = std::thread::Builder::new()
                    .name(format!("nmea {local}"))
                    .spawn(move || {
                        let mut buf = vec![0u8; 65_536];
                        while !halt.load(Ordering::Relaxed) {
                            match sock.recv(&mut buf) {
                                Ok(n) => {
                                    if let Ok(mut c) = shared.counts.lock() {
                                        c.datagrams += 1;
                                        c.bytes += n as u64;
                                    }
                                    if !hand_on(&buf[..n], &tx, &shared) {
                                        return;
                                    }
                                }
                                Err(e) if retry(&e) => {}
                                Err(_) => return,
                            }
                        }
                    })
                    .map_err(|e| io_err(addr, e))?;
                threads.lock().expect("fresh").push(h);
                local
            }
            NmeaInput::Tcp(addr) => {
                let l = TcpListener::bind(addr).map_err(|e| io_err(addr, e))?;
                l.set_nonblocking(true).map_err(|e| io_err(addr, e))?;
                let local = l.local_addr().map_err(|e| io_err(addr, e))?;
                let (halt, shared, all) = (halt.clone(), shared.clone(), threads.clone());
                let h = std::thread::Builder::new()
                    .name(format!("nmea {local}"))
                    .spawn(move || {
                        while !halt.load(Ordering::Relaxed) {
                            match l.accept() {
                                Ok((stream, _)) => {
                                    if let Ok(mut c) = shared.counts.lock() {
                                        c.datagrams += 1;
                                    }
                                    let (tx, halt, shared) =
                                        (tx.clone(), halt.clone(), shared.clone());
                                    if let Ok(h) = std::thread::Builder::new()
                                        .name(format!("nmea conn {local}"))
                                        .spawn(move || read_tcp(stream, tx, halt, shared))
                                        && let Ok(mut v) = all.lock()
                                    {
                                        v.push(h);
                                    }
                                }
                                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                                    std::thread::sleep(POLL / 5);
                                }
                                Err(_) => std::thread::sleep(POLL),
                            }
                        }
                    })
                    .map_err(|e| io_err(addr, e))?;
                threads.lock().expect("fresh").push(h);
                local
            }
        };
        Ok(NmeaReceiver {
            local_addr,
            rx,
            halt,
            shared,
            threads,
        })
    }

    /// The sentences received since the last call, in arrival order.
    pub fn drain(&mut self) -> Vec<Sentence> {
        self.rx.try_iter().collect()
    }

    /// The counts so far.
    pub fn counts(&self) -> NmeaCounts {
        self.shared
            .counts
            .lock()
            .map(|c| c.clone())
            .unwrap_or_default()
    }

    /// Stops the threads and returns the sentences still queued.
    pub fn stop(&mut self) -> Vec<Sentence> {
        self.halt.store(true, Ordering::Relaxed);
        let hs: Vec<JoinHandle<()>> = self
            .threads
            .lock()
            .map(|mut v| v.drain(..).collect())
            .unwrap_or_default();
        for h in hs {
            let _ = h.join();
        }
        self.drain()
    }
}

impl Drop for NmeaReceiver {
    fn drop(&mut self) {
        self.halt.store(true, Ordering::Relaxed);
    }
}

fn read_tcp(
    stream: TcpStream,
    tx: SyncSender<Sentence>,
    halt: Arc<AtomicBool>,
    shared: Arc<Shared>,
) {
    if stream.set_nonblocking(false).is_err() || stream.set_read_timeout(Some(POLL)).is_err() {
        return;
    }
    let mut r = BufReader::new(stream);
    let mut line = Vec::new();
    while !halt.load(Ordering::Relaxed) {
        match r.read_until(b'\n', &mut line) {
            Ok(0) => {
                if !line.is_empty() {
                    hand_on(&line, &tx, &shared);
                }
                return;
            }
            Ok(n) => {
                if let Ok(mut c) = shared.counts.lock() {
                    c.bytes += n as u64;
                }
                if line.ends_with(b"\n") {
                    if !hand_on(&line, &tx, &shared) {
                        return;
                    }
                    line.clear();
                } else if line.len() > MAX_LINE {
                    if let Ok(mut c) = shared.counts.lock() {
                        c.rejected += 1;
                    }
                    line.clear();
                }
            }
            // A timeout keeps the partial line in `line`: read_until appends.
            Err(e) if retry(&e) => {}
            Err(_) => return,
        }
    }
}

/// A GGA waiting for its date.
#[derive(Debug, Clone, Copy)]
struct Gga {
    tod: f64,
    lat: f64,
    lon: f64,
    h: f64,
}

/// What [`OnlineNmea`] counted.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct OnlineCounts {
    /// Sentences given.
    pub sentences: u64,
    /// Fixes added to the track.
    pub fixes: u64,
    /// GGA without a fix (quality 0) or RMC with status V.
    pub invalid: u64,
    /// Sentences that are neither GGA nor RMC, or do not parse.
    pub ignored: u64,
    /// Fixes not later than the latest one, dropped.
    pub out_of_order: u64,
}

/// The track so far, from NMEA sentences given one at a time (see the module docs).
#[derive(Debug, Clone)]
pub struct OnlineNmea {
    height: NmeaHeight,
    cfg_zone: Option<UtmZone>,
    zone: Option<UtmZone>,
    window_s: f64,
    last_rmc: Option<(i64, f64)>,
    anchor: Option<f64>,
    /// GGAs not yet dated, in order.
    undated: Vec<Gga>,
    /// Sample times and positions (the last `window_s`).
    t: VecDeque<f64>,
    p: VecDeque<[f64; 3]>,
    counts: OnlineCounts,
}

impl OnlineNmea {
    /// An empty track: `cfg` gives the zone and the NMEA height, `window_s` how much of the
    /// track is kept.
    pub fn new(cfg: &GnssConfig, window_s: f64) -> Result<OnlineNmea> {
        let cfg_zone = super::config_zone(cfg)?;
        Ok(OnlineNmea {
            height: cfg.nmea_height,
            cfg_zone,
            zone: cfg_zone,
            window_s,
            last_rmc: None,
            anchor: None,
            undated: Vec::new(),
            t: VecDeque::new(),
            p: VecDeque::new(),
            counts: OnlineCounts::default(),
        })
    }

    /// A Unix time of the LiDAR data, to date a track without RMC sentences.
    pub fn set_anchor(&mut self, unix_s: f64) {
        if self.anchor.is_none() && unix_s.is_finite() {
            self.anchor = Some(unix_s);
            if self.last_rmc.is_none() {
                let pending = std::mem::take(&mut self.undated);
                let tods: Vec<f64> = pending.iter().map(|g| g.tod).collect();
                let times = resolve_day_times(&tods, unix_s);
                for (g, t) in pending.into_iter().zip(times) {
                    self.add(t, g);
                }
            }
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> &OnlineCounts {
        &self.counts
    }

    /// Time of the latest sample.
    pub fn latest(&self) -> Option<f64> {
        self.t.back().copied()
    }

    fn dated(day: i64, rtod: f64, tod: f64) -> f64 {
        let mut d = day as f64;
        if tod < rtod - DAY_S / 2.0 {
            d += 1.0;
        } else if tod > rtod + DAY_S / 2.0 {
            d -= 1.0;
        }
        d * DAY_S + tod
    }

    fn add(&mut self, t: f64, g: Gga) {
        let zone = *self.zone.get_or_insert_with(|| UtmZone::of(g.lat, g.lon));
        if let Some(&last) = self.t.back()
            && t <= last
        {
            self.counts.out_of_order += 1;
            return;
        }
        let (e, n) = to_utm(g.lat, g.lon, zone);
        self.t.push_back(t);
        self.p.push_back([e, n, g.h]);
        self.counts.fixes += 1;
        while let Some(&first) = self.t.front() {
            if t - first > self.window_s && self.t.len() > 2 {
                self.t.pop_front();
                self.p.pop_front();
            } else {
                break;
            }
        }
    }

    /// Takes one sentence (from its `$`; checksum already checked, as [`accept_line`] does).
    pub fn push(&mut self, sentence: &str) {
        self.counts.sentences += 1;
        let s = sentence.trim();
        let Some(body) = s.strip_prefix('$') else {
            self.counts.ignored += 1;
            return;
        };
        let body = body.split_once('*').map_or(body, |(b, _)| b);
        let f: Vec<&str> = body.split(',').collect();
        match f[0].get(2..).unwrap_or("") {
            "GGA" if f.len() >= 10 => {
                let quality = f[6].trim();
                if quality.is_empty() || quality == "0" || f[2].is_empty() {
                    self.counts.invalid += 1;
                    return;
                }
                let parsed = (|| {
                    let tod = parse_hhmmss(f[1])?;
                    let lat = parse_coord(f[2], f[3], 2, "N", "S")?;
                    let lon = parse_coord(f[4], f[5], 3, "E", "W")?;
                    let alt: f64 = f[9].parse().ok().filter(|v: &f64| v.is_finite())?;
                    let sep: f64 = match f.get(11).map(|s| s.trim()) {
                        Some(s) if !s.is_empty() => s.parse().ok()?,
                        _ => 0.0,
                    };
                    let h = match self.height {
                        NmeaHeight::Ellipsoidal => alt + sep,
                        NmeaHeight::Orthometric => alt,
                    };
                    Some(Gga { tod, lat, lon, h })
                })();
                let Some(g) = parsed else {
                    self.counts.ignored += 1;
                    return;
                };
                match self.last_rmc {
                    Some((day, rtod)) => self.add(Self::dated(day, rtod, g.tod), g),
                    None => match self.anchor {
                        Some(a) => {
                            let t = resolve_day_times(&[g.tod], a)[0];
                            self.add(t, g);
                        }
                        None => self.undated.push(g),
                    },
                }
            }
            "RMC" if f.len() >= 10 => {
                if f[2] != "A" {
                    self.counts.invalid += 1;
                    return;
                }
                let (Some(tod), Some(day)) = (parse_hhmmss(f[1]), parse_ddmmyy(f[9])) else {
                    self.counts.ignored += 1;
                    return;
                };
                if self.last_rmc.is_none() {
                    // Fixes before the first RMC take its date.
                    for g in std::mem::take(&mut self.undated) {
                        self.add(Self::dated(day, tod, g.tod), g);
                    }
                }
                self.last_rmc = Some((day, tod));
            }
            _ => self.counts.ignored += 1,
        }
    }

    /// The track so far (the kept window), or `None` with fewer than two samples.
    pub fn track(&self, name: &Path) -> Option<(Track, TrackReport)> {
        if self.t.len() < 2 {
            return None;
        }
        let zone = self.zone.or(self.cfg_zone)?;
        let track = Track {
            t: self.t.iter().copied().collect(),
            p: self.p.iter().copied().collect(),
            zone,
        };
        let (median, max) = track.intervals();
        let report = TrackReport {
            path: name.to_path_buf(),
            format: "nmea".into(),
            samples_read: self.counts.fixes as usize,
            invalid_fixes_skipped: self.counts.invalid as usize,
            records_ignored: self.counts.ignored as usize,
            duplicates_dropped: 0,
            reordered: 0,
            date_from_lidar: self.last_rmc.is_none(),
            zone: zone.to_string(),
            samples: track.len(),
            median_interval_s: median,
            max_interval_s: max,
        };
        Some((track, report))
    }
}

/// A read that timed out or was interrupted: try again (the sockets poll with a timeout).
fn retry(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::WouldBlock
            | std::io::ErrorKind::TimedOut
            | std::io::ErrorKind::Interrupted
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use pointcloud::nmea::{Fix, gga_sentence, rmc_sentence};
    use std::io::Write;

    fn fixes() -> Vec<Fix> {
        (0..20)
            .map(|i| Fix {
                unix_s: 1_533_110_590.0 + f64::from(i) * 0.1,
                lat_deg: 41.6 + f64::from(i) * 1e-6,
                lon_deg: 0.6,
                height_m: 250.0,
            })
            .collect()
    }

    fn sentences() -> Vec<String> {
        fixes()
            .iter()
            .flat_map(|f| [gga_sentence(f), rmc_sentence(f, 1.0, 0.0)])
            .map(|s| s.trim_end().to_string())
            .collect()
    }

    /// The online track equals the file reader's track on the same sentences.
    fn check_against_file(got: &[String]) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.nmea");
        std::fs::write(&path, got.join("\n") + "\n").unwrap();
        let (file_track, _) = super::super::load_track(&path, &GnssConfig::default(), 0.0).unwrap();
        let mut on = OnlineNmea::new(&GnssConfig::default(), 1e9).unwrap();
        for s in got {
            on.push(s);
        }
        let (t, _) = on.track(&path).unwrap();
        assert_eq!(t, file_track);
        assert_eq!(on.counts().fixes as usize, t.len());
    }

    #[test]
    fn online_track_equals_the_file_reader() {
        let s = sentences();
        check_against_file(&s);
        // A GGA before the first RMC waits for it.
        let mut on = OnlineNmea::new(&GnssConfig::default(), 1e9).unwrap();
        on.push(&s[0]);
        assert!(on.latest().is_none());
        on.push(&s[1]);
        let t = on.latest().unwrap();
        assert!((t - fixes()[0].unix_s).abs() < 1e-3, "{t}");
    }

    #[test]
    fn the_window_bounds_the_track() {
        let mut on = OnlineNmea::new(&GnssConfig::default(), 0.5).unwrap();
        for s in sentences() {
            on.push(&s);
        }
        let (t, _) = on.track(Path::new("x")).unwrap();
        assert!(t.len() <= 7, "{}", t.len());
        assert_eq!(on.counts().fixes, 20);
    }

    #[test]
    fn lines_with_a_bad_checksum_are_rejected() {
        let s = sentences();
        assert_eq!(accept_line(s[0].as_bytes()).as_deref(), Some(s[0].as_str()));
        let with_prefix = format!("12:00:00 {}\r", s[0]);
        assert_eq!(
            accept_line(with_prefix.as_bytes()).as_deref(),
            Some(s[0].as_str())
        );
        let mut bad = s[0].clone();
        bad.replace_range(7..8, "9");
        assert!(accept_line(bad.as_bytes()).is_none());
        assert!(accept_line(b"no sentence").is_none());
    }

    fn collect(rx: &mut NmeaReceiver, n: usize) -> Vec<String> {
        let t0 = std::time::Instant::now();
        let mut got = Vec::new();
        while got.len() < n && t0.elapsed() < Duration::from_secs(10) {
            got.extend(rx.drain().into_iter().map(|s| s.text));
            std::thread::sleep(Duration::from_millis(10));
        }
        got
    }

    #[test]
    fn udp_receiver_hands_on_every_sentence_in_order() {
        let mut rx = NmeaReceiver::bind(&NmeaInput::parse("udp://127.0.0.1:0").unwrap()).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let s = sentences();
        // One sentence per datagram, then two in one datagram, then a corrupt one.
        for x in &s[..s.len() - 2] {
            tx.send_to(x.as_bytes(), rx.local_addr).unwrap();
            std::thread::sleep(Duration::from_micros(200));
        }
        let pair = format!("{}\r\n{}\r\n", s[s.len() - 2], s[s.len() - 1]);
        tx.send_to(pair.as_bytes(), rx.local_addr).unwrap();
        tx.send_to(b"$GPGGA,bad*00", rx.local_addr).unwrap();
        let got = collect(&mut rx, s.len());
        assert_eq!(got, s);
        std::thread::sleep(Duration::from_millis(100));
        rx.stop();
        let c = rx.counts();
        assert_eq!((c.sentences, c.rejected), (s.len() as u64, 1), "{c:?}");
        assert_eq!(c.datagrams, s.len() as u64);
        check_against_file(&got);
    }

    #[test]
    fn tcp_receiver_reads_lines_across_writes_and_connections() {
        let mut rx = NmeaReceiver::bind(&NmeaInput::parse("tcp://127.0.0.1:0").unwrap()).unwrap();
        let s = sentences();
        let all = s.join("\r\n") + "\r\n";
        let (a, b) = all.as_bytes().split_at(all.len() / 2 + 3);
        let mut c1 = TcpStream::connect(rx.local_addr).unwrap();
        c1.write_all(a).unwrap();
        c1.flush().unwrap();
        std::thread::sleep(Duration::from_millis(120));
        c1.write_all(b).unwrap();
        drop(c1);
        let got = collect(&mut rx, s.len());
        assert_eq!(got, s);
        let mut c2 = TcpStream::connect(rx.local_addr).unwrap();
        c2.write_all(s[0].as_bytes()).unwrap();
        drop(c2);
        let again = collect(&mut rx, 1);
        assert_eq!(again, vec![s[0].clone()]);
        rx.stop();
        assert_eq!(rx.counts().datagrams, 2);
        assert!(matches!(
            NmeaInput::parse("ftp://x:1"),
            Err(Error::Config(_))
        ));
        assert_eq!(
            NmeaInput::parse("g.nmea").unwrap(),
            NmeaInput::File("g.nmea".into())
        );
    }
}
