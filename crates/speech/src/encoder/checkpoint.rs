//! Reader for PyTorch's legacy (pre-zip) `torch.save` format, for exactly what resemblyzer's
//! `pretrained.pt` needs.
//!
//! Layout: five pickles back to back (magic number, protocol version, system info, the saved object,
//! the list of storage keys), then each storage in key order as an 8-byte little-endian element count
//! followed by its raw little-endian elements. Tensors in the object are `_rebuild_tensor_v2` calls
//! whose first argument is a persistent id `('storage', <type>, key, location, size, None)`.
//!
//! The pickle machine below implements the opcodes protocol 2 uses for such files; anything else is
//! an error, never a panic. Values are immutable and shared (`Rc`), so a crafted file cannot make
//! the memo copy data exponentially.

use std::collections::HashMap;
use std::rc::Rc;

/// Magic number that opens a legacy torch file.
const LEGACY_MAGIC: i128 = 0x1950_a86a_20f9_469c_fc6c;
/// The only legacy protocol version PyTorch ever wrote.
const LEGACY_PROTOCOL: i128 = 1001;
/// Bound on the pickle machine's work, far above the ~6000 opcodes of a real checkpoint.
const MAX_OPCODES: usize = 10_000_000;

/// Why a checkpoint could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file ended inside a pickle or a storage.
    #[error("checkpoint truncated at byte {0}")]
    Truncated(usize),
    /// The first pickle is not torch's magic number (e.g. a zip-format checkpoint).
    #[error("not a legacy PyTorch checkpoint (bad magic number)")]
    BadMagic,
    /// A protocol version other than 1001.
    #[error("unsupported legacy protocol version {0}")]
    BadProtocol(String),
    /// A big-endian file.
    #[error("checkpoint was written on a big-endian machine")]
    BigEndian,
    /// An opcode this reader does not implement (position, opcode byte).
    #[error("unsupported pickle opcode {1:#04x} at byte {0}")]
    UnsupportedOpcode(usize, u8),
    /// The pickle itself is inconsistent (stack underflow, missing mark, bad memo index...).
    #[error("malformed pickle at byte {0}: {1}")]
    Malformed(usize, String),
    /// The object has not the expected shape (missing key, wrong type...).
    #[error("unexpected checkpoint content: {0}")]
    Content(String),
    /// A tensor's shape differs from what the model needs.
    #[error("tensor {name} has shape {found:?}, expected {expected:?}")]
    Shape {
        /// Parameter name.
        name: String,
        /// Shape in the file.
        found: Vec<usize>,
        /// Shape the model needs.
        expected: Vec<usize>,
    },
    /// A tensor view reaches outside its storage.
    #[error("tensor {0} reaches outside its storage")]
    OutOfBounds(String),
}

/// A pickled value, as far as this reader needs to understand it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Value {
    None,
    Bool(bool),
    Int(i128),
    Float(f64),
    Str(String),
    Bytes(Vec<u8>),
    Tuple(Vec<Rc<Value>>),
    List(Vec<Rc<Value>>),
    Dict(Vec<(Rc<Value>, Rc<Value>)>),
    Global {
        module: String,
        name: String,
    },
    PersistentId(Rc<Value>),
    /// A tensor rebuilt by `torch._utils._rebuild_tensor_v2`.
    Tensor(TensorRef),
    /// Any other `callable(*args)`, kept unevaluated.
    Call(Rc<Value>, Rc<Value>),
}

impl Value {
    fn as_int(&self) -> Option<i128> {
        match self {
            Value::Int(i) => Some(*i),
            Value::Bool(b) => Some(i128::from(*b)),
            _ => None,
        }
    }

    pub(crate) fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Dict(items) => items
                .iter()
                .find(|(k, _)| matches!(&**k, Value::Str(s) if s == key))
                .map(|(_, v)| &**v),
            _ => None,
        }
    }
}

/// A view into a storage: `storage[offset + sum(i_k * stride_k)]`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TensorRef {
    pub(crate) storage_key: String,
    pub(crate) storage_type: String,
    pub(crate) storage_len: u64,
    pub(crate) offset: u64,
    pub(crate) size: Vec<usize>,
    pub(crate) stride: Vec<usize>,
}

/// Bytes of one element of a torch storage type, or None for a type we do not know.
fn element_size(storage_type: &str) -> Option<usize> {
    Some(match storage_type {
        "FloatStorage" | "IntStorage" => 4,
        "DoubleStorage" | "LongStorage" => 8,
        "HalfStorage" | "ShortStorage" | "BFloat16Storage" => 2,
        "ByteStorage" | "CharStorage" | "BoolStorage" => 1,
        _ => return None,
    })
}

struct Machine<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Machine<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], CheckpointError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.data.len())
            .ok_or(CheckpointError::Truncated(self.pos))?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn u8(&mut self) -> Result<u8, CheckpointError> {
        Ok(self.take(1)?[0])
    }

    fn u16(&mut self) -> Result<u16, CheckpointError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn u32(&mut self) -> Result<u32, CheckpointError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn line(&mut self) -> Result<String, CheckpointError> {
        let start = self.pos;
        let rest = &self.data[start..];
        let nl = rest
            .iter()
            .position(|&c| c == b'\n')
            .ok_or(CheckpointError::Truncated(self.data.len()))?;
        self.pos = start + nl + 1;
        String::from_utf8(rest[..nl].to_vec())
            .map_err(|_| CheckpointError::Malformed(start, "non-UTF-8 name".into()))
    }

    fn utf8(&mut self, n: usize) -> Result<String, CheckpointError> {
        let at = self.pos;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec())
            .map_err(|_| CheckpointError::Malformed(at, "invalid UTF-8 string".into()))
    }

    /// Runs one pickle from the current position to its STOP and returns its value.
    fn load(&mut self) -> Result<Rc<Value>, CheckpointError> {
        let mut stack: Vec<Rc<Value>> = Vec::new();
        let mut marks: Vec<usize> = Vec::new();
        let mut memo: HashMap<u32, Rc<Value>> = HashMap::new();
        for _ in 0..MAX_OPCODES {
            let at = self.pos;
            let op = self.u8()?;
            let bad = |m: &str| CheckpointError::Malformed(at, m.to_string());
            match op {
                0x80 => {
                    let proto = self.u8()?;
                    if proto > 5 {
                        return Err(bad("unknown pickle protocol"));
                    }
                }
                b'.' => {
                    return stack.pop().ok_or_else(|| bad("STOP with an empty stack"));
                }
                b'(' => marks.push(stack.len()),
                b'N' => stack.push(Rc::new(Value::None)),
                0x88 => stack.push(Rc::new(Value::Bool(true))),
                0x89 => stack.push(Rc::new(Value::Bool(false))),
                b'K' => {
                    let v = self.u8()?;
                    stack.push(Rc::new(Value::Int(i128::from(v))));
                }
                b'M' => {
                    let v = self.u16()?;
                    stack.push(Rc::new(Value::Int(i128::from(v))));
                }
                b'J' => {
                    let v = self.u32()? as i32;
                    stack.push(Rc::new(Value::Int(i128::from(v))));
                }
                0x8a => {
                    let n = usize::from(self.u8()?);
                    if n > 16 {
                        return Err(bad("integer wider than 128 bits"));
                    }
                    let b = self.take(n)?;
                    let mut v: i128 = 0;
                    for (i, &byte) in b.iter().enumerate() {
                        v |= i128::from(byte) << (8 * i);
                    }
                    // Two's complement sign extension.
                    if n > 0 && n < 16 && b[n - 1] & 0x80 != 0 {
                        v -= 1i128 << (8 * n);
                    }
                    stack.push(Rc::new(Value::Int(v)));
                }
                b'G' => {
                    let b = self.take(8)?;
                    let mut a = [0u8; 8];
                    a.copy_from_slice(b);
                    stack.push(Rc::new(Value::Float(f64::from_be_bytes(a))));
                }
                b'X' => {
                    let n = self.u32()? as usize;
                    let s = self.utf8(n)?;
                    stack.push(Rc::new(Value::Str(s)));
                }
                0x8c => {
                    let n = usize::from(self.u8()?);
                    let s = self.utf8(n)?;
                    stack.push(Rc::new(Value::Str(s)));
                }
                b'T' => {
                    let n = self.u32()? as usize;
                    let b = self.take(n)?.to_vec();
                    stack.push(Rc::new(Value::Bytes(b)));
                }
                b'U' => {
                    let n = usize::from(self.u8()?);
                    let b = self.take(n)?.to_vec();
                    stack.push(Rc::new(Value::Bytes(b)));
                }
                b'}' => stack.push(Rc::new(Value::Dict(Vec::new()))),
                b']' => stack.push(Rc::new(Value::List(Vec::new()))),
                b')' => stack.push(Rc::new(Value::Tuple(Vec::new()))),
                b't' => {
                    let m = marks.pop().ok_or_else(|| bad("TUPLE without MARK"))?;
                    if m > stack.len() {
                        return Err(bad("MARK above the stack"));
                    }
                    let items = stack.split_off(m);
                    stack.push(Rc::new(Value::Tuple(items)));
                }
                0x85..=0x87 => {
                    let n = usize::from(op - 0x84);
                    if stack.len() < n {
                        return Err(bad("TUPLEn with too few items"));
                    }
                    let items = stack.split_off(stack.len() - n);
                    stack.push(Rc::new(Value::Tuple(items)));
                }
                b'q' | b'r' => {
                    let idx = if op == b'q' {
                        u32::from(self.u8()?)
                    } else {
                        self.u32()?
                    };
                    let top = stack.last().ok_or_else(|| bad("PUT with an empty stack"))?;
                    memo.insert(idx, Rc::clone(top));
                }
                b'h' | b'j' => {
                    let idx = if op == b'h' {
                        u32::from(self.u8()?)
                    } else {
                        self.u32()?
                    };
                    let v = memo
                        .get(&idx)
                        .ok_or_else(|| bad("GET of an unset memo slot"))?;
                    stack.push(Rc::clone(v));
                }
                b'a' => {
                    let item = stack
                        .pop()
                        .ok_or_else(|| bad("APPEND with an empty stack"))?;
                    let list = stack
                        .last_mut()
                        .ok_or_else(|| bad("APPEND without a list"))?;
                    match Rc::make_mut(list) {
                        Value::List(items) => items.push(item),
                        _ => return Err(bad("APPEND to a non-list")),
                    }
                }
                b'e' => {
                    let m = marks.pop().ok_or_else(|| bad("APPENDS without MARK"))?;
                    if m == 0 || m > stack.len() {
                        return Err(bad("APPENDS without a list"));
                    }
                    let items = stack.split_off(m);
                    match Rc::make_mut(&mut stack[m - 1]) {
                        Value::List(list) => list.extend(items),
                        _ => return Err(bad("APPENDS to a non-list")),
                    }
                }
                b's' => {
                    if stack.len() < 3 {
                        return Err(bad("SETITEM with too few items"));
                    }
                    let v = stack.pop().ok_or_else(|| bad("stack underflow"))?;
                    let k = stack.pop().ok_or_else(|| bad("stack underflow"))?;
                    match stack.last_mut().map(Rc::make_mut) {
                        Some(Value::Dict(items)) => items.push((k, v)),
                        _ => return Err(bad("SETITEM on a non-dict")),
                    }
                }
                b'u' => {
                    let m = marks.pop().ok_or_else(|| bad("SETITEMS without MARK"))?;
                    if m == 0 || m > stack.len() || !(stack.len() - m).is_multiple_of(2) {
                        return Err(bad("SETITEMS with a bad item count"));
                    }
                    let flat = stack.split_off(m);
                    match Rc::make_mut(&mut stack[m - 1]) {
                        Value::Dict(items) => {
                            let mut it = flat.into_iter();
                            while let (Some(k), Some(v)) = (it.next(), it.next()) {
                                items.push((k, v));
                            }
                        }
                        _ => return Err(bad("SETITEMS on a non-dict")),
                    }
                }
                b'c' => {
                    let module = self.line()?;
                    let name = self.line()?;
                    stack.push(Rc::new(Value::Global { module, name }));
                }
                b'Q' => {
                    let pid = stack
                        .pop()
                        .ok_or_else(|| bad("BINPERSID with an empty stack"))?;
                    stack.push(Rc::new(Value::PersistentId(pid)));
                }
                b'R' => {
                    let args = stack
                        .pop()
                        .ok_or_else(|| bad("REDUCE with an empty stack"))?;
                    let callable = stack
                        .pop()
                        .ok_or_else(|| bad("REDUCE without a callable"))?;
                    stack.push(Rc::new(
                        reduce(callable, args).map_err(|m| CheckpointError::Malformed(at, m))?,
                    ));
                }
                b'b' => {
                    // BUILD sets attributes (here: an OrderedDict's `_metadata`), which we do not need.
                    stack
                        .pop()
                        .ok_or_else(|| bad("BUILD with an empty stack"))?;
                    if stack.is_empty() {
                        return Err(bad("BUILD without an object"));
                    }
                }
                _ => return Err(CheckpointError::UnsupportedOpcode(at, op)),
            }
        }
        Err(CheckpointError::Malformed(
            self.pos,
            "pickle does not stop".into(),
        ))
    }
}

/// Evaluates the two calls a torch state dict contains; other calls are kept as data.
fn reduce(callable: Rc<Value>, args: Rc<Value>) -> Result<Value, String> {
    let Value::Global { module, name } = &*callable else {
        return Ok(Value::Call(callable, args));
    };
    match (module.as_str(), name.as_str()) {
        ("collections", "OrderedDict") => Ok(Value::Dict(Vec::new())),
        ("torch._utils", "_rebuild_tensor_v2") => {
            let Value::Tuple(a) = &*args else {
                return Err("tensor arguments are not a tuple".into());
            };
            if a.len() < 4 {
                return Err("too few tensor arguments".into());
            }
            let Value::PersistentId(pid) = &*a[0] else {
                return Err("tensor without a storage".into());
            };
            let Value::Tuple(p) = &**pid else {
                return Err("storage id is not a tuple".into());
            };
            if p.len() < 5 || !matches!(&*p[0], Value::Str(s) if s == "storage") {
                return Err("storage id is not ('storage', ...)".into());
            }
            let storage_type = match &*p[1] {
                Value::Global { name, .. } => name.clone(),
                _ => return Err("storage type is not a class".into()),
            };
            let Value::Str(storage_key) = &*p[2] else {
                return Err("storage key is not a string".into());
            };
            let storage_len = p[4]
                .as_int()
                .and_then(|v| u64::try_from(v).ok())
                .ok_or("bad storage size")?;
            let offset = a[1]
                .as_int()
                .and_then(|v| u64::try_from(v).ok())
                .ok_or("bad tensor offset")?;
            let dims = |v: &Value| -> Result<Vec<usize>, String> {
                let Value::Tuple(items) = v else {
                    return Err("tensor size/stride is not a tuple".into());
                };
                items
                    .iter()
                    .map(|x| {
                        x.as_int()
                            .and_then(|i| usize::try_from(i).ok())
                            .ok_or_else(|| "bad dimension".to_string())
                    })
                    .collect()
            };
            let size = dims(&a[2])?;
            let stride = dims(&a[3])?;
            if size.len() != stride.len() {
                return Err("size and stride of different ranks".into());
            }
            Ok(Value::Tensor(TensorRef {
                storage_key: storage_key.clone(),
                storage_type,
                storage_len,
                offset,
                size,
                stride,
            }))
        }
        _ => Ok(Value::Call(callable, args)),
    }
}

fn collect_tensors<'v>(v: &'v Value, out: &mut Vec<&'v TensorRef>) {
    match v {
        Value::Tensor(t) => out.push(t),
        Value::Tuple(items) | Value::List(items) => {
            items.iter().for_each(|i| collect_tensors(i, out))
        }
        Value::Dict(items) => items.iter().for_each(|(k, v)| {
            collect_tensors(k, out);
            collect_tensors(v, out);
        }),
        Value::Call(c, a) => {
            collect_tensors(c, out);
            collect_tensors(a, out);
        }
        _ => {}
    }
}

/// A loaded checkpoint: the saved object and the float storages by key.
pub(crate) struct Checkpoint {
    pub(crate) object: Rc<Value>,
    storages: HashMap<String, Vec<f32>>,
}

impl Checkpoint {
    /// Parses a whole legacy checkpoint file.
    pub(crate) fn parse(bytes: &[u8]) -> Result<Self, CheckpointError> {
        let mut m = Machine {
            data: bytes,
            pos: 0,
        };
        let magic = m.load().map_err(|e| match e {
            CheckpointError::UnsupportedOpcode(..)
            | CheckpointError::Malformed(..)
            | CheckpointError::Truncated(_) => CheckpointError::BadMagic,
            other => other,
        })?;
        if magic.as_int() != Some(LEGACY_MAGIC) {
            return Err(CheckpointError::BadMagic);
        }
        let protocol = m.load()?;
        if protocol.as_int() != Some(LEGACY_PROTOCOL) {
            return Err(CheckpointError::BadProtocol(format!("{protocol:?}")));
        }
        let sys_info = m.load()?;
        if sys_info.get("little_endian") != Some(&Value::Bool(true)) {
            return Err(CheckpointError::BigEndian);
        }
        let object = m.load()?;
        let keys = m.load()?;
        let Value::List(keys) = &*keys else {
            return Err(CheckpointError::Content(
                "storage keys are not a list".into(),
            ));
        };

        let mut tensors = Vec::new();
        collect_tensors(&object, &mut tensors);
        let mut types: HashMap<&str, &str> = HashMap::new();
        for t in &tensors {
            types.insert(&t.storage_key, &t.storage_type);
        }
        let mut storages = HashMap::new();
        for key in keys {
            let Value::Str(key) = &**key else {
                return Err(CheckpointError::Content(
                    "storage key is not a string".into(),
                ));
            };
            let ty = types.get(key.as_str()).ok_or_else(|| {
                CheckpointError::Content(format!("storage {key} is used by no tensor"))
            })?;
            let elem = element_size(ty)
                .ok_or_else(|| CheckpointError::Content(format!("unknown storage type {ty}")))?;
            let count_at = m.pos;
            let count = u64::from_le_bytes(
                m.take(8)?
                    .try_into()
                    .map_err(|_| CheckpointError::Truncated(count_at))?,
            );
            let len = usize::try_from(count)
                .ok()
                .and_then(|c| c.checked_mul(elem))
                .ok_or(CheckpointError::Truncated(count_at))?;
            let raw = m.take(len)?;
            if *ty == "FloatStorage" {
                let v = raw
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect();
                storages.insert(key.clone(), v);
            }
        }
        Ok(Self { object, storages })
    }

    /// The float tensor named `name` in the state dict `dict`, checked against `shape`, gathered into
    /// a contiguous row-major vector.
    pub(crate) fn tensor(
        &self,
        dict: &Value,
        name: &str,
        shape: &[usize],
    ) -> Result<Vec<f32>, CheckpointError> {
        let Some(Value::Tensor(t)) = dict.get(name) else {
            return Err(CheckpointError::Content(format!("no tensor {name}")));
        };
        if t.size != shape {
            return Err(CheckpointError::Shape {
                name: name.into(),
                found: t.size.clone(),
                expected: shape.to_vec(),
            });
        }
        let storage = self.storages.get(&t.storage_key).ok_or_else(|| {
            CheckpointError::Content(format!("tensor {name} is not in a float storage"))
        })?;
        if storage.len() as u64 != t.storage_len {
            return Err(CheckpointError::Content(format!(
                "storage of {name} has {} elements, its id says {}",
                storage.len(),
                t.storage_len
            )));
        }
        // Largest index the view touches; every index is then inside the storage.
        let mut last = t.offset;
        for (&n, &s) in t.size.iter().zip(&t.stride) {
            if n == 0 {
                return Ok(Vec::new());
            }
            last = (n as u64 - 1)
                .checked_mul(s as u64)
                .and_then(|d| last.checked_add(d))
                .ok_or_else(|| CheckpointError::OutOfBounds(name.into()))?;
        }
        if last >= storage.len() as u64 {
            return Err(CheckpointError::OutOfBounds(name.into()));
        }
        let total: usize = shape.iter().product();
        let mut out = Vec::with_capacity(total);
        let mut index = vec![0usize; shape.len()];
        for _ in 0..total {
            let at = t.offset as usize
                + index
                    .iter()
                    .zip(&t.stride)
                    .map(|(i, s)| i * s)
                    .sum::<usize>();
            out.push(storage[at]);
            for d in (0..shape.len()).rev() {
                index[d] += 1;
                if index[d] < shape[d] {
                    break;
                }
                index[d] = 0;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pickle bytes for a small legacy checkpoint holding one 2x3 float tensor named `w`, viewing a
    /// storage of `storage_len` floats from `offset` (row-major).
    pub(crate) fn tiny_checkpoint(offset: u8, storage_len: u8, data: &[f32]) -> Vec<u8> {
        let mut f = Vec::new();
        // magic
        f.extend_from_slice(&[0x80, 2, 0x8a, 10]);
        f.extend_from_slice(&LEGACY_MAGIC.to_le_bytes()[..10]);
        f.push(b'.');
        f.extend_from_slice(&[0x80, 2, b'M', 0xe9, 0x03, b'.']);
        // {'little_endian': True}
        f.extend_from_slice(&[0x80, 2, b'}', b'X', 13, 0, 0, 0]);
        f.extend_from_slice(b"little_endian");
        f.extend_from_slice(&[0x88, b's', b'.']);
        // {'model_state': OrderedDict(w=_rebuild_tensor_v2(('storage', FloatStorage, 'k0', 'cpu', n, None), off, (2,3), (3,1), False, OrderedDict()))}
        f.extend_from_slice(&[0x80, 2, b'}', b'X', 11, 0, 0, 0]);
        f.extend_from_slice(b"model_state");
        f.extend_from_slice(b"ccollections\nOrderedDict\nq\x00)R(X\x01\x00\x00\x00w");
        f.extend_from_slice(b"ctorch._utils\n_rebuild_tensor_v2\n((X\x07\x00\x00\x00storage");
        f.extend_from_slice(b"ctorch\nFloatStorage\nX\x02\x00\x00\x00k0X\x03\x00\x00\x00cpuK");
        f.push(storage_len);
        f.extend_from_slice(b"NtQK");
        f.push(offset);
        f.extend_from_slice(b"K\x02K\x03\x86K\x03K\x01\x86\x89h\x00)RtRus.");
        // ['k0']
        f.extend_from_slice(b"\x80\x02]X\x02\x00\x00\x00k0a.");
        f.extend_from_slice(&(data.len() as u64).to_le_bytes());
        for v in data {
            f.extend_from_slice(&v.to_le_bytes());
        }
        f
    }

    #[test]
    fn reads_a_tensor_view_with_offset() {
        let data: Vec<f32> = (0..8).map(|i| i as f32).collect();
        let file = tiny_checkpoint(2, 8, &data);
        let ck = Checkpoint::parse(&file).expect("parses");
        let state = ck.object.get("model_state").expect("model_state").clone();
        let w = ck.tensor(&state, "w", &[2, 3]).expect("tensor");
        assert_eq!(w, vec![2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        assert!(matches!(
            ck.tensor(&state, "w", &[3, 2]),
            Err(CheckpointError::Shape { .. })
        ));
        assert!(matches!(
            ck.tensor(&state, "nope", &[1]),
            Err(CheckpointError::Content(_))
        ));
    }

    #[test]
    fn corrupted_files_give_errors_not_panics() {
        let data: Vec<f32> = (0..8).map(|i| i as f32).collect();
        let good = tiny_checkpoint(2, 8, &data);
        // Every truncation point fails cleanly.
        for n in 0..good.len() {
            assert!(
                Checkpoint::parse(&good[..n]).is_err(),
                "prefix of {n} bytes parsed"
            );
        }
        // Flipping bytes anywhere never panics (it may still parse when the byte is data).
        for i in 0..good.len() {
            let mut bad = good.clone();
            bad[i] ^= 0xa5;
            let _ = Checkpoint::parse(&bad).map(|ck| {
                if let Some(state) = ck.object.get("model_state") {
                    let _ = ck.tensor(&state.clone(), "w", &[2, 3]);
                }
            });
        }
        // A view past the end of its storage.
        let ck = Checkpoint::parse(&tiny_checkpoint(3, 8, &data)).expect("parses");
        let state = ck.object.get("model_state").expect("model_state").clone();
        assert!(matches!(
            ck.tensor(&state, "w", &[2, 3]),
            Err(CheckpointError::OutOfBounds(_))
        ));
        // A zip checkpoint (PyTorch >= 1.6) is not the legacy format.
        assert!(matches!(
            Checkpoint::parse(b"PK\x03\x04rest"),
            Err(CheckpointError::BadMagic)
        ));
        // Storage count disagreeing with the storage id.
        let ck = Checkpoint::parse(&tiny_checkpoint(0, 9, &data)).expect("parses");
        let state = ck.object.get("model_state").expect("model_state").clone();
        assert!(ck.tensor(&state, "w", &[2, 3]).is_err());
    }
}
