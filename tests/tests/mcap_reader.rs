//! The lenient MCAP reader of the end-to-end helpers: a complete file, and the same file cut short as a
//! killed writer leaves it (complete chunks, no summary, no end magic).

use std::collections::BTreeMap;
use std::io::Cursor;

use cdpr_e2e::read_mcap;

fn write(chunks: usize, per_chunk: usize) -> Vec<u8> {
    let mut buf = Cursor::new(Vec::new());
    {
        let opts = mcap::WriteOptions::new().compression(None).disable_seeking(true);
        let mut w = opts.create(&mut buf).unwrap();
        let sid = w.add_schema("cdpr.LoopTiming", "jsonschema", b"{}").unwrap();
        let ch = w.add_channel(sid, "/cdpr/timing", "json", &BTreeMap::new()).unwrap();
        let mut seq = 0;
        for _ in 0..chunks {
            for _ in 0..per_chunk {
                seq += 1;
                let header = mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: seq,
                    log_time: seq as u64,
                    publish_time: seq as u64,
                };
                w.write_to_known_channel(&header, format!("{{\"cycle\":{seq}}}").as_bytes()).unwrap();
            }
            w.flush().unwrap();
        }
        w.finish().unwrap();
    }
    buf.into_inner()
}

#[test]
fn complete_and_truncated_logs_read() {
    let bytes = write(3, 10);
    let dir = std::env::temp_dir().join(format!("cdpr-e2e-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let full = dir.join("full.mcap");
    std::fs::write(&full, &bytes).unwrap();
    let m = read_mcap(&full).unwrap();
    assert!(m.complete);
    assert_eq!(m.counts["/cdpr/timing"], 30);
    assert_eq!(m.schemas["/cdpr/timing"], "cdpr.LoopTiming");
    assert_eq!(m.first["/cdpr/timing"]["cycle"], 1);

    // Cut in the middle of the summary section and in the middle of the data: what was complete reads.
    for cut in [bytes.len() - 20, bytes.len() * 2 / 3] {
        let part = dir.join(format!("cut{cut}.mcap"));
        std::fs::write(&part, &bytes[..cut]).unwrap();
        let m = read_mcap(&part).unwrap();
        assert!(!m.complete);
        let n = m.counts["/cdpr/timing"];
        // Complete chunks read whole; the mcap reader also yields the complete messages of a cut chunk.
        assert!((10..=30).contains(&n), "{n}");
    }
}
