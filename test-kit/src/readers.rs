//! Arbitrary bytes into the master's readers: the SSP `.ssd`/`.ssv` reader, an FMU whose
//! `modelDescription.xml` is the bytes (read by our XML check, then by the `fmi` importer),
//! and the archive unpacker. Shared by the seeded test `master/tests/robust_readers.rs` and
//! the libFuzzer targets in `fuzz/`, through the kit's `readers` feature (which alone makes
//! the kit depend on the master). Each function must return (Ok or a named error), never
//! panic, never write outside its scratch folder.

use cosim::{ComponentDescription, Limits, Options, System, SystemDescription};
use std::io::Write;
use std::path::Path;

/// `.ssd` bytes (with a `.ssv` of the same bytes beside it) through `System::load`, which
/// reads the description and would load the FMUs it names.
pub fn ssd(data: &[u8], dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir.join("work")).unwrap();
    let ssd = dir.join("s.ssd");
    std::fs::write(&ssd, data).unwrap();
    std::fs::write(dir.join("p.ssv"), data).unwrap();
    let options = Options {
        workdir: Some(dir.join("work")),
        ..Default::default()
    };
    if let Err(e) = cosim::ssp::read_ssd(&ssd, dir, true) {
        assert_names_a_file(&e.to_string(), dir);
    }
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(tree) = cosim::ssp::parse_xml(text, &ssd) {
            let _ = cosim::ssp::parameter_set(&tree, &ssd);
        }
    }
    match System::load(&ssd, &options) {
        Ok(_) => {}
        Err(e) => assert_names_a_file(&e.to_string(), dir),
    }
    assert_confined(dir, &["s.ssd", "p.ssv", "work"]);
}

/// A refusal of the `.ssd` or `.ssv` bytes names the file it read (`s.ssd`, `p.ssv`, or a
/// file the description names), and an XML syntax error also where in it (line or byte), so a
/// user can find what was wrong.
fn assert_names_a_file(message: &str, dir: &Path) {
    // Every file the bytes can name resolves under the case folder, so a message naming a
    // file holds that folder's path.
    assert!(
        message.contains(&*dir.to_string_lossy()),
        "`{message}` names no file under {}",
        dir.display()
    );
    if message.to_lowercase().contains("xml") && message.contains("syntax") {
        assert!(
            message.contains("line") || message.contains("at byte"),
            "`{message}` names no position"
        );
    }
}

/// An FMU archive holding `modelDescription.xml` = the bytes (and no binary), loaded as a
/// component: the XML check, the importer and the ModelStructure reader see the bytes.
pub fn model_description(data: &[u8], dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir.join("work")).unwrap();
    let fmu = dir.join("m.fmu");
    {
        let mut z = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
        let opts = zip::write::SimpleFileOptions::default();
        z.start_file("modelDescription.xml", opts).unwrap();
        z.write_all(data).unwrap();
        z.finish().unwrap();
    }
    let desc = SystemDescription {
        name: "s".into(),
        components: vec![ComponentDescription {
            name: "c".into(),
            source: fmu.clone(),
        }],
        ..Default::default()
    };
    let options = Options {
        workdir: Some(dir.join("work")),
        ..Default::default()
    };
    match System::new(desc, &options) {
        Ok(_) => panic!("an FMU without a binary loaded"),
        Err(e) => assert!(e.to_string().contains("m.fmu"), "{e}"),
    }
    assert_confined(dir, &["m.fmu", "work"]);
    assert_eq!(
        std::fs::read_dir(dir.join("work")).unwrap().count(),
        0,
        "work folder left behind"
    );
}

/// The bytes as an `.fmu` and as an `.ssp` archive: unpacked with small limits, loaded.
pub fn archive(data: &[u8], dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir.join("work")).unwrap();
    let limits = Limits {
        max_entry_bytes: 1 << 20,
        max_total_bytes: 4 << 20,
        max_entries: 64,
        ..Limits::default()
    };
    let path = dir.join("a.ssp");
    std::fs::write(&path, data).unwrap();
    std::fs::create_dir_all(dir.join("out")).unwrap();
    let _ = cosim::archive::extract(&path, &dir.join("out"), &limits);
    let options = Options {
        workdir: Some(dir.join("work")),
        limits,
        ..Default::default()
    };
    let _ = System::load(&path, &options);
    assert_confined(dir, &["a.ssp", "out", "work"]);
    assert_eq!(std::fs::read_dir(dir.join("work")).unwrap().count(), 0);
}

/// Only `names` at the top of `dir`, nothing beside `dir`, and no link inside `out`.
fn assert_confined(dir: &Path, names: &[&str]) {
    for e in std::fs::read_dir(dir).unwrap() {
        let n = e.unwrap().file_name();
        assert!(
            names.iter().any(|x| n == *x),
            "unexpected file {n:?} in {}",
            dir.display()
        );
    }
    let out = dir.join("out");
    if out.is_dir() {
        walk(&out);
    }
}

fn walk(d: &Path) {
    for e in std::fs::read_dir(d).unwrap() {
        let e = e.unwrap();
        let t = e.file_type().unwrap();
        assert!(
            !t.is_symlink(),
            "a link was unpacked: {}",
            e.path().display()
        );
        if t.is_dir() {
            walk(&e.path());
        }
    }
}

/// Seeded mutations of real inputs (SplitMix64): truncation, bit flips, byte and token
/// insertions, duplication of a slice, deep nesting.
pub struct Mutator(pub u64);

impl Mutator {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
    pub fn mutate(&mut self, seed: &[u8]) -> Vec<u8> {
        const TOKENS: &[&[u8]] = &[
            b"<",
            b">",
            b"\"",
            b"&",
            b"&#0;",
            b"&#x110000;",
            b"&bogus;",
            b"<![CDATA[",
            b"]]>",
            b"<!DOCTYPE x [<!ENTITY a \"aaaaaaaaaa\">]>",
            b"&a;",
            b"</",
            b"/>",
            b"=",
            b"\0",
            b"\xff\xfe",
            b"\xc3",
            b"-1",
            b"4294967296",
            b"1e400",
            b"NaN",
            b"..",
            b"/etc/passwd",
            b"../../../x",
            b"file:///etc/passwd",
            b"99999999999999999999",
        ];
        let mut v = seed.to_vec();
        for _ in 0..1 + self.below(6) {
            let len = v.len();
            match self.below(7) {
                0 => v.truncate(self.below(len + 1)),
                1 if len > 0 => {
                    let i = self.below(len);
                    v[i] ^= 1 << self.below(8);
                }
                2 => {
                    let t = TOKENS[self.below(TOKENS.len())];
                    let i = self.below(len + 1);
                    v.splice(i..i, t.iter().copied());
                }
                3 if len > 0 => {
                    let a = self.below(len);
                    let b = (a + self.below(200)).min(len);
                    let i = self.below(len + 1);
                    let chunk = v[a..b].to_vec();
                    v.splice(i..i, chunk);
                }
                4 if len > 0 => {
                    let a = self.below(len);
                    let b = (a + self.below(64)).min(len);
                    v.drain(a..b);
                }
                5 => {
                    let i = self.below(len + 1);
                    let n = self.below(200);
                    let nest = b"<a>".repeat(n);
                    v.splice(i..i, nest);
                }
                _ if len > 0 => {
                    let i = self.below(len);
                    v[i] = self.next_u64() as u8;
                }
                _ => {}
            }
        }
        v
    }
}
