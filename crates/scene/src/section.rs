//! Typed extraction from a TOML table with errors that name the dotted key.

use crate::SceneError;
use toml::{Table, Value};

pub(crate) struct Section {
    prefix: String,
    table: Table,
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a datetime",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

impl Section {
    pub fn new(prefix: &str, table: Table) -> Self {
        Section {
            prefix: prefix.to_string(),
            table,
        }
    }

    pub fn key(&self, k: &str) -> String {
        if self.prefix.is_empty() {
            k.to_string()
        } else {
            format!("{}.{k}", self.prefix)
        }
    }

    fn wrong(&self, k: &str, want: &str, v: &Value) -> SceneError {
        SceneError::invalid(
            self.key(k),
            format!("expected {want}, found {} ({v})", type_name(v)),
        )
    }

    pub fn check_keys(&self, allowed: &[&str]) -> Result<(), SceneError> {
        for k in self.table.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(SceneError::invalid(
                    self.key(k),
                    format!(
                        "unknown key (allowed here: {}){}",
                        allowed.join(", "),
                        crate::did_you_mean(k, allowed)
                    ),
                ));
            }
        }
        Ok(())
    }

    pub fn check_keys_for_model(&self, allowed: &[&str], model: &str) -> Result<(), SceneError> {
        for k in self.table.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(SceneError::invalid(
                    self.key(k),
                    format!(
                        "not a parameter of model \"{model}\" (its parameters: {}){}",
                        allowed.join(", "),
                        crate::did_you_mean(k, allowed)
                    ),
                ));
            }
        }
        Ok(())
    }

    pub fn section(&mut self, k: &str) -> Result<Section, SceneError> {
        match self.table.remove(k) {
            None => Ok(Section::new(&self.key(k), Table::new())),
            Some(Value::Table(t)) => Ok(Section::new(&self.key(k), t)),
            Some(v) => Err(self.wrong(k, "a table", &v)),
        }
    }

    pub fn value(&self, k: &str) -> Option<&Value> {
        self.table.get(k)
    }

    pub fn opt_f64(&self, k: &str) -> Result<Option<f64>, SceneError> {
        let v = match self.table.get(k) {
            None => return Ok(None),
            Some(Value::Float(f)) => *f,
            Some(Value::Integer(i)) => *i as f64,
            Some(v) => return Err(self.wrong(k, "a number", v)),
        };
        if !v.is_finite() {
            return Err(SceneError::invalid(
                self.key(k),
                format!("{v}: must be finite"),
            ));
        }
        Ok(Some(v))
    }

    pub fn req_f64(&self, k: &str) -> Result<f64, SceneError> {
        self.opt_f64(k)?
            .ok_or_else(|| SceneError::invalid(self.key(k), "required, missing"))
    }

    pub fn opt_i64(&self, k: &str) -> Result<Option<i64>, SceneError> {
        match self.table.get(k) {
            None => Ok(None),
            Some(Value::Integer(i)) => Ok(Some(*i)),
            Some(v) => Err(self.wrong(k, "an integer", v)),
        }
    }

    pub fn req_usize(&self, k: &str) -> Result<usize, SceneError> {
        let i = self
            .opt_i64(k)?
            .ok_or_else(|| SceneError::invalid(self.key(k), "required, missing"))?;
        usize::try_from(i)
            .map_err(|_| SceneError::invalid(self.key(k), format!("{i}: must be >= 0")))
    }

    pub fn opt_str(&self, k: &str) -> Result<Option<String>, SceneError> {
        match self.table.get(k) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.wrong(k, "a string", v)),
        }
    }

    pub fn req_str(&self, k: &str) -> Result<String, SceneError> {
        self.opt_str(k)?
            .ok_or_else(|| SceneError::invalid(self.key(k), "required, missing"))
    }

    pub fn opt_bool(&self, k: &str) -> Result<Option<bool>, SceneError> {
        match self.table.get(k) {
            None => Ok(None),
            Some(Value::Boolean(b)) => Ok(Some(*b)),
            Some(v) => Err(self.wrong(k, "a boolean", v)),
        }
    }
}
