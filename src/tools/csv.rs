//! The one CSV writer of every export (`profile --sweep` of any parameter, the quality
//! sweep): a header, then rows of as many fields, a field quoted when it holds a comma,
//! a quote or a line break (RFC 4180), so a device name such as `llvmpipe (LLVM 15.0.6,
//! 256 bits)` stays one field.

/// A CSV document being written.
#[derive(Debug, Clone)]
pub struct Csv {
    text: String,
    columns: usize,
}

impl Csv {
    /// A document with this header row.
    pub fn new<S: AsRef<str>>(header: &[S]) -> Csv {
        let mut c = Csv {
            text: String::new(),
            columns: header.len(),
        };
        c.push(header);
        c
    }

    /// Appends a row; it must have as many fields as the header.
    pub fn row<S: AsRef<str>>(&mut self, fields: &[S]) {
        assert_eq!(
            fields.len(),
            self.columns,
            "a CSV row of the header's width"
        );
        self.push(fields);
    }

    fn push<S: AsRef<str>>(&mut self, fields: &[S]) {
        let quoted: Vec<String> = fields.iter().map(|f| quote(f.as_ref())).collect();
        self.text.push_str(&quoted.join(","));
        self.text.push('\n');
    }

    /// The document's text.
    pub fn finish(self) -> String {
        self.text
    }
}

/// The fields of one line written by [`Csv`] (quoted fields unquoted, `""` → `"`).
pub fn split(line: &str) -> Vec<String> {
    let mut fields = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                chars.next();
                fields.last_mut().expect("one field").push('"');
            }
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(String::new()),
            c => fields.last_mut().expect("one field").push(c),
        }
    }
    fields
}

fn quote(field: &str) -> String {
    if field.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_with_commas_and_quotes_are_quoted() {
        let mut c = Csv::new(&["a", "b"]);
        c.row(&["llvmpipe (LLVM 15.0.6, 256 bits)", "say \"hi\""]);
        c.row(&["1", ""]);
        let text = c.finish();
        assert_eq!(
            text,
            "a,b\n\"llvmpipe (LLVM 15.0.6, 256 bits)\",\"say \"\"hi\"\"\"\n1,\n"
        );
        let lines: Vec<Vec<String>> = text.lines().map(split).collect();
        assert_eq!(lines[1], ["llvmpipe (LLVM 15.0.6, 256 bits)", "say \"hi\""]);
        assert_eq!(lines[2], ["1", ""]);
    }
}
