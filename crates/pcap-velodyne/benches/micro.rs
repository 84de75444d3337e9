//! Criterion micro-benchmarks of the decoder on the shared synthetic capture
//! ([`pcap_velodyne::encode::write_synthetic_capture`], what `examples/gen_capture.rs` writes for
//! benches/decode): the container layer alone (pcap records → UDP payloads) and the whole decode
//! (packets → point columns) for single and dual returns, from memory.
//!
//! `cargo bench -p pcap-velodyne --bench micro` (side-by-side numbers against velodyne_decoder
//! are in benches/decode).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pcap_velodyne::container::Captured;
use pcap_velodyne::encode::write_synthetic_capture;
use pcap_velodyne::{DecodeConfig, Model, PacketSource, ReturnMode, decode_reader};
use std::hint::black_box;
use std::path::Path;

const BYTES: u64 = 4_000_000;

fn capture(mode: ReturnMode) -> Vec<u8> {
    write_synthetic_capture(Vec::new(), Model::Vlp16, mode, BYTES)
        .expect("in-memory capture")
        .0
}

fn benches(c: &mut Criterion) {
    let cfg = DecodeConfig::default();
    let name = Path::new("synthetic.pcap");
    let mut g = c.benchmark_group("pcap-velodyne");
    for (label, mode) in [
        ("strongest", ReturnMode::Strongest),
        ("dual", ReturnMode::Dual),
    ] {
        let bytes = capture(mode);
        let points = decode_reader(&bytes[..], name, &cfg)
            .expect("decodes")
            .cloud
            .len();
        g.throughput(Throughput::Elements(points as u64));
        g.bench_function(format!("decode_vlp16_{label}_4MB"), |b| {
            b.iter(|| decode_reader(black_box(&bytes[..]), name, &cfg).expect("decodes"))
        });
        if mode == ReturnMode::Strongest {
            g.throughput(Throughput::Bytes(bytes.len() as u64));
            g.bench_function("container_pcap_4MB", |b| {
                b.iter(|| {
                    let mut src = PacketSource::from_reader(
                        black_box(&bytes[..]),
                        name,
                        cfg.data_port,
                        cfg.position_port,
                        &cfg.mcap_topic,
                    )
                    .expect("pcap");
                    let mut n = 0usize;
                    while let Some(p) = src.next_packet().expect("records") {
                        n += match p {
                            Captured::Data { payload, .. } | Captured::Position { payload, .. } => {
                                black_box(payload).len()
                            }
                        };
                    }
                    n
                })
            });
        }
    }
    g.finish();
}

criterion_group! {
    name = micro;
    config = Criterion::default()
        .sample_size(20)
        .measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(micro);
