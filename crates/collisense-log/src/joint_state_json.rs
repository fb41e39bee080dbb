//! A fast reader of `collisense.JointState` JSON messages, for replay.
//!
//! A replay decodes hundreds of thousands of joint states per second, 42 floats each, and
//! serde_json's exact float parser (the `float_roundtrip` feature, needed for bit-exact round
//! trips) spends most of that time on the floats. This reader handles the layout the schema
//! fixes (the keys in any order, any JSON whitespace, `null` for a non-finite number) and
//! parses the numbers with fast-float2, which rounds correctly as serde_json does, so both
//! give the same bits. Anything else (an unknown or repeated key, an escape in a key, a
//! number out of range, a missing field) returns `None`, and the caller falls back to
//! serde_json, which accepts what it accepts and names what is wrong.

use crate::messages::{JointStateMsg, Stamp};

struct Cursor<'a> {
    b: &'a [u8],
    i: usize,
}

impl<'a> Cursor<'a> {
    fn ws(&mut self) {
        while let Some(&c) = self.b.get(self.i) {
            if !matches!(c, b' ' | b'\t' | b'\n' | b'\r') {
                break;
            }
            self.i += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.b.get(self.i).copied()
    }

    fn eat(&mut self, c: u8) -> Option<()> {
        (self.peek()? == c).then(|| self.i += 1)
    }

    /// A key without escapes.
    fn key(&mut self) -> Option<&'a [u8]> {
        self.eat(b'"')?;
        let start = self.i;
        loop {
            match *self.b.get(self.i)? {
                b'"' => break,
                b'\\' => return None,
                c if c < 0x20 => return None,
                _ => self.i += 1,
            }
        }
        let k = &self.b[start..self.i];
        self.i += 1;
        self.eat(b':')?;
        Some(k)
    }

    /// After an element: a comma (`false`, more follow) or `close` (`true`), both taken.
    fn closes(&mut self, close: u8) -> Option<bool> {
        let c = self.peek()?;
        self.i += 1;
        match c {
            b',' => Some(false),
            c if c == close => Some(true),
            _ => None,
        }
    }

    fn digits(&mut self) -> usize {
        let start = self.i;
        while self.b.get(self.i).is_some_and(u8::is_ascii_digit) {
            self.i += 1;
        }
        self.i - start
    }

    /// A JSON number (RFC 8259 grammar), finite as f64; `null` is `NaN` when `nullable`.
    ///
    /// fast-float2 finds the number's end as it parses (eight digits at a time); what it
    /// accepts beyond JSON's grammar (a leading `+`, `inf`, `nan`, a leading zero, a point
    /// without digits after it) is then refused.
    fn number(&mut self, nullable: bool) -> Option<f64> {
        if self.peek()? == b'n' {
            return (nullable && self.b[self.i..].starts_with(b"null")).then(|| {
                self.i += 4;
                f64::NAN
            });
        }
        let (x, n) = fast_float2::parse_partial::<f64, _>(&self.b[self.i..]).ok()?;
        let s = &self.b[self.i..self.i + n];
        let d = s.strip_prefix(b"-").unwrap_or(s);
        if !d.first()?.is_ascii_digit()
            || (d[0] == b'0' && d.get(1).is_some_and(u8::is_ascii_digit))
            || s.last() == Some(&b'.')
            || s.windows(2).any(|w| w[0] == b'.' && !w[1].is_ascii_digit())
        {
            return None;
        }
        self.i += n;
        x.is_finite().then_some(x)
    }

    /// A u32 written as a plain integer.
    fn uint(&mut self) -> Option<u32> {
        self.ws();
        let start = self.i;
        let n = self.digits();
        if n == 0 || n > 10 || (n > 1 && self.b[start] == b'0') {
            return None;
        }
        let v = self.b[start..self.i]
            .iter()
            .fold(0u64, |v, &d| v * 10 + u64::from(d - b'0'));
        // "1.0" or "1e3" is not an integer.
        if matches!(self.b.get(self.i), Some(b'.' | b'e' | b'E')) {
            return None;
        }
        u32::try_from(v).ok()
    }

    fn array(&mut self, out: &mut Vec<f64>) -> Option<()> {
        self.eat(b'[')?;
        if self.peek()? == b']' {
            self.i += 1;
            return Some(());
        }
        loop {
            out.push(self.number(true)?);
            if self.closes(b']')? {
                return Some(());
            }
        }
    }

    fn stamp(&mut self) -> Option<Stamp> {
        self.eat(b'{')?;
        let (mut sec, mut nsec) = (None, None);
        loop {
            let slot = match self.key()? {
                b"sec" => &mut sec,
                b"nsec" => &mut nsec,
                _ => return None,
            };
            if slot.replace(self.uint()?).is_some() {
                return None;
            }
            if self.closes(b'}')? {
                break;
            }
        }
        Some(Stamp {
            sec: sec?,
            nsec: nsec?,
        })
    }
}

/// Parses one `collisense.JointState` message; `None` means "ask serde_json".
#[cfg(test)]
pub(crate) fn parse(data: &[u8]) -> Option<JointStateMsg> {
    let mut m = JointStateMsg::default();
    parse_into(data, &mut m).then_some(m)
}

/// One `collisense.JointState` message into `m`, reusing its vectors; `false` means "ask serde_json" (`m` is then
/// left half filled).
pub(crate) fn parse_into(data: &[u8], m: &mut JointStateMsg) -> bool {
    parse_fields(data, m).is_some()
}

fn parse_fields(data: &[u8], m: &mut JointStateMsg) -> Option<()> {
    let mut c = Cursor { b: data, i: 0 };
    m.t = None;
    for v in m.arrays_mut() {
        v.clear();
    }
    // Bit k: field k seen (timestamp, t, q, qd, theta, theta_dot, tau_m, tau_j).
    let mut seen = 0u8;
    c.eat(b'{')?;
    if c.peek()? == b'}' {
        return None;
    }
    loop {
        let key = c.key()?;
        let bit = match key {
            b"timestamp" => 0,
            b"t" => 1,
            b"q" => 2,
            b"qd" => 3,
            b"theta" => 4,
            b"theta_dot" => 5,
            b"tau_m" => 6,
            b"tau_j" => 7,
            _ => return None,
        };
        if seen & (1 << bit) != 0 {
            return None;
        }
        seen |= 1 << bit;
        match bit {
            0 => m.timestamp = c.stamp()?,
            1 => {
                let t = c.number(true)?;
                m.t = (!t.is_nan()).then_some(t);
            }
            _ => {
                let v = match bit {
                    2 => &mut m.q,
                    3 => &mut m.qd,
                    4 => &mut m.theta,
                    5 => &mut m.theta_dot,
                    6 => &mut m.tau_m,
                    _ => &mut m.tau_j,
                };
                c.array(v)?;
            }
        }
        if c.closes(b'}')? {
            break;
        }
    }
    c.ws();
    // Every field but `t` is required, and nothing may follow the object.
    (seen | 2 == 0xff && c.i == data.len()).then_some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn serde(s: &str) -> Option<JointStateMsg> {
        serde_json::from_str(s).ok()
    }

    #[test]
    fn agrees_with_serde_json_or_declines() {
        let ok = [
            r#"{"timestamp":{"sec":1,"nsec":2},"t":1.000000002,"q":[0.1,-2e-3,null],"qd":[],"theta":[1],"theta_dot":[0],"tau_m":[-0.0],"tau_j":[1.7976931348623157e308]}"#,
            r#" { "tau_j" : [ 5E+2 ] , "q":[3.141592653589793] ,"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"timestamp":{ "nsec" : 0, "sec" : 4294967295 } } "#,
            r#"{"timestamp":{"sec":0,"nsec":0},"t":null,"q":[4.9e-324],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[0.30000000000000004]}"#,
        ];
        for s in ok {
            let fast = parse(s.as_bytes()).unwrap_or_else(|| panic!("declined {s}"));
            let slow = serde(s).expect("serde");
            let bits = |m: &JointStateMsg| {
                m.arrays()
                    .iter()
                    .flat_map(|v| v.iter().map(|x| x.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&fast), bits(&slow), "{s}");
            assert_eq!(fast.timestamp, slow.timestamp);
            assert_eq!(fast.t.map(f64::to_bits), slow.t.map(f64::to_bits));
        }
        let declined = [
            "",
            "{}",
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[1],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1]}"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[1],"q":[1],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"extra":0,"q":[1],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":1.0,"nsec":2},"q":[1],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":4294967296,"nsec":2},"q":[1],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[1e400],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[01],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[1.],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[.5],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[1,],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[NaN],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[1],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]} x"#,
            r#"{"timestamp":{"sec":1,"nsec":2},"q":[1],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]"#,
            r#"{"time\u0073tamp":{"sec":1,"nsec":2},"q":[1],"qd":[1],"theta":[1],"theta_dot":[1],"tau_m":[1],"tau_j":[1]}"#,
        ];
        for s in declined {
            assert!(parse(s.as_bytes()).is_none(), "accepted {s}");
        }
        // Every prefix of a valid message is declined, never a panic.
        let full = ok[0].as_bytes();
        for k in 0..full.len() {
            assert!(parse(&full[..k]).is_none());
        }
    }

    #[test]
    fn random_floats_agree_bit_for_bit() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if !v.is_finite() {
                continue;
            }
            let s = format!(
                r#"{{"timestamp":{{"sec":0,"nsec":0}},"q":[{}],"qd":[{:e}],"theta":[],"theta_dot":[],"tau_m":[],"tau_j":[]}}"#,
                serde_json::to_string(&v).unwrap(),
                v
            );
            let fast = parse(s.as_bytes()).expect(&s);
            let slow = serde(&s).expect(&s);
            assert_eq!(fast.q[0].to_bits(), slow.q[0].to_bits(), "{s}");
            assert_eq!(fast.qd[0].to_bits(), slow.qd[0].to_bits(), "{s}");
            assert_eq!(fast.q[0].to_bits(), v.to_bits(), "{s}");
        }
    }
}
