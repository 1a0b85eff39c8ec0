//! Where the record's bytes go: the file, or memory once the file failed ([`Sink`]), under
//! the MCAP writer.

use std::io::{BufWriter, Write};
use std::sync::{Arc, OnceLock};

use mcap::write::NoSeek;

pub(super) type McapWriter = mcap::Writer<NoSeek<BufWriter<Sink>>>;

/// Where the record's bytes go: the `.mcap.partial` file until a write to it fails (a full
/// disk, a failing drive), then memory, up to a bound. A record kept in memory is written
/// whole to the fallback directory when it closes ([`RecordOptions::fallback_dir`]).
pub(super) struct Sink {
    pub(super) out: Box<dyn Write + Send>,
    /// Bytes the file took.
    pub(super) written: u64,
    /// Everything after `written`, once the file failed.
    pub(super) spill: Option<Vec<u8>>,
    pub(super) limit: usize,
    /// Why the file failed (set once; read by the writer's status).
    pub(super) why: Arc<OnceLock<String>>,
}

impl Sink {
    fn spill(&mut self, e: &std::io::Error) -> &mut Vec<u8> {
        let _ = self.why.set(e.to_string());
        self.spill.get_or_insert_with(Vec::new)
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let limit = self.limit;
        let spill = match &mut self.spill {
            Some(s) => s,
            None => match self.out.write(buf) {
                Ok(n) => {
                    self.written += n as u64;
                    return Ok(n);
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => return Err(e),
                Err(e) => self.spill(&e),
            },
        };
        if spill.len() + buf.len() > limit {
            return Err(std::io::Error::other(format!(
                "the file failed and the {} of memory the record may use instead are full",
                crate::space::human_bytes(limit as u64)
            )));
        }
        spill.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.spill.is_none()
            && let Err(e) = self.out.flush()
        {
            self.spill(&e);
        }
        Ok(())
    }
}
