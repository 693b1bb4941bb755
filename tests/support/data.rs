//! Reference numbers and test sizes read from a TOML file under `tests/data/`.

/// A parsed data file.
pub struct Data(toml::Table);

impl Data {
    /// The TOML `text` of the data file `name` (named in the panic when it does not parse).
    pub fn parse(text: &str, name: &str) -> Data {
        Data(toml::from_str(text).unwrap_or_else(|e| panic!("{name}: {e}")))
    }

    /// `table.key` as a number (an integer is read as one).
    pub fn num(&self, table: &str, key: &str) -> f64 {
        as_num(&self.0[table][key]).unwrap_or_else(|| panic!("{table}.{key} is not a number"))
    }

    /// `table.key` as a list of numbers (integers are read as numbers).
    pub fn floats(&self, table: &str, key: &str) -> Vec<f64> {
        self.0[table][key]
            .as_array()
            .unwrap_or_else(|| panic!("{table}.{key} is not an array"))
            .iter()
            .map(|v| as_num(v).unwrap_or_else(|| panic!("{table}.{key}: {v} is not a number")))
            .collect()
    }
}

fn as_num(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}
