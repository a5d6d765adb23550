//! A table as named, documented Arrow columns; the single source of both the Parquet files
//! and their published description in results-schema/.

use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, StringArray, UInt32Array, UInt64Array};
use std::sync::Arc;

#[derive(Clone, Debug)]
pub struct Col {
    pub name: &'static str,
    pub unit: &'static str,
    pub doc: &'static str,
    pub nullable: bool,
    pub data: ArrayRef,
}

#[derive(Clone, Debug)]
pub struct Table {
    pub name: &'static str,
    pub doc: &'static str,
    pub columns: Vec<Col>,
}

impl Table {
    pub fn new(name: &'static str, doc: &'static str) -> Self {
        Table {
            name,
            doc,
            columns: vec![],
        }
    }

    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.data.len())
    }

    fn push(
        mut self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        nullable: bool,
        data: ArrayRef,
    ) -> Self {
        if let Some(first) = self.columns.first() {
            assert_eq!(
                first.data.len(),
                data.len(),
                "column {name} of table {} has a different length",
                self.name
            );
        }
        self.columns.push(Col {
            name,
            unit,
            doc,
            nullable,
            data,
        });
        self
    }

    pub fn f64(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = f64>,
    ) -> Self {
        self.push(name, unit, doc, false, Arc::new(Float64Array::from_iter_values(v)))
    }

    /// An unsigned 64-bit identity (a seed: not a count, never subtracted).
    pub fn u64(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = u64>,
    ) -> Self {
        self.push(name, unit, doc, false, Arc::new(UInt64Array::from_iter_values(v)))
    }

    /// A count, stored as Int64 (signed: differences of counts stay right in pandas and
    /// polars, where unsigned ones wrap around).
    pub fn count(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = u64>,
    ) -> Self {
        let values = v.into_iter().map(|x| i64::try_from(x).unwrap_or(i64::MAX));
        self.push(name, unit, doc, false, Arc::new(Int64Array::from_iter_values(values)))
    }

    pub fn u32(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = u32>,
    ) -> Self {
        self.push(name, unit, doc, false, Arc::new(UInt32Array::from_iter_values(v)))
    }

    pub fn bool(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = bool>,
    ) -> Self {
        let a: BooleanArray = v.into_iter().map(Some).collect();
        self.push(name, unit, doc, false, Arc::new(a))
    }

    /// A boolean column with nulls.
    pub fn opt_bool(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = Option<bool>>,
    ) -> Self {
        let a: BooleanArray = v.into_iter().collect();
        self.push(name, unit, doc, true, Arc::new(a))
    }

    pub fn str<S: AsRef<str>>(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = S>,
    ) -> Self {
        let a: StringArray = v.into_iter().map(|s| Some(s.as_ref().to_string())).collect();
        self.push(name, unit, doc, false, Arc::new(a))
    }

    pub fn opt_f64(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = Option<f64>>,
    ) -> Self {
        let a: Float64Array = v.into_iter().collect();
        self.push(name, unit, doc, true, Arc::new(a))
    }

    /// A number column whose missing values (NaN where computed) are written as null, so that
    /// readers see one kind of "missing" in every tool.
    pub fn f64_or_null(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = f64>,
    ) -> Self {
        self.opt_f64(name, unit, doc, v.into_iter().map(|x| (!x.is_nan()).then_some(x)))
    }

    /// A text column whose missing values ("" where computed) are written as null.
    pub fn str_or_null<S: AsRef<str>>(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = S>,
    ) -> Self {
        let v = v
            .into_iter()
            .map(|s| Some(s.as_ref().to_string()).filter(|s| !s.is_empty()));
        self.opt_str(name, unit, doc, v)
    }

    pub fn opt_str(
        self,
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        v: impl IntoIterator<Item = Option<String>>,
    ) -> Self {
        let a: StringArray = v.into_iter().collect();
        self.push(name, unit, doc, true, Arc::new(a))
    }

    /// The published description: a Markdown page with one row per column.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "# Table `{}`\n\n{}\n\n| column | Arrow type | unit | nullable | meaning |\n|---|---|---|---|---|\n",
            self.name, self.doc
        );
        for c in &self.columns {
            s += &format!(
                "| `{}` | {} | {} | {} | {} |\n",
                c.name,
                c.data.data_type(),
                if c.unit.is_empty() { "–" } else { c.unit },
                if c.nullable { "yes" } else { "no" },
                // a bare | would end the cell
                c.doc.replace('|', "\\|")
            );
        }
        s
    }
}
