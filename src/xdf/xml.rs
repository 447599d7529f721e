//! The XML of XDF headers and footers as small element trees: a name, a text and
//! children, no attributes (LabRecorder and liblsl write none).

use std::fmt::Write as _;

/// An XML element.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Element {
    pub name: String,
    /// The element's own text (trimmed); empty for elements with children.
    pub text: String,
    pub children: Vec<Element>,
}

impl Element {
    pub fn new(name: &str) -> Self {
        Self { name: name.to_owned(), text: String::new(), children: Vec::new() }
    }

    /// An element holding only `text`.
    #[expect(clippy::needless_pass_by_value, reason = "numbers and strings alike, by value")]
    pub fn leaf(name: &str, text: impl ToString) -> Self {
        Self { name: name.to_owned(), text: text.to_string(), children: Vec::new() }
    }

    /// Adds a child holding only `text`.
    pub fn with(mut self, name: &str, text: impl ToString) -> Self {
        self.children.push(Self::leaf(name, text));
        self
    }

    /// Adds `child`.
    pub fn with_child(mut self, child: Self) -> Self {
        self.children.push(child);
        self
    }

    /// The first child named `name`.
    pub fn child(&self, name: &str) -> Option<&Self> {
        self.children.iter().find(|c| c.name == name)
    }

    /// The first child named `name`, added when there is none.
    pub fn child_mut(&mut self, name: &str) -> &mut Self {
        let index = self.children.iter().position(|c| c.name == name).unwrap_or_else(|| {
            self.children.push(Self::new(name));
            self.children.len() - 1
        });
        &mut self.children[index]
    }

    /// Every child named `name`.
    pub fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Self> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    /// The element at a `/`-separated path of child names below this one.
    pub fn at(&self, path: &str) -> Option<&Self> {
        path.split('/').try_fold(self, |element, name| element.child(name))
    }

    /// The text at `path`, when the element exists.
    pub fn text_at(&self, path: &str) -> Option<&str> {
        self.at(path).map(|e| e.text.as_str())
    }

    /// Parses a document; the error says what is wrong and where.
    pub fn parse(text: &str) -> Result<Self, String> {
        let document = roxmltree::Document::parse(text).map_err(|e| e.to_string())?;
        Ok(Self::from_node(document.root_element()))
    }

    fn from_node(node: roxmltree::Node<'_, '_>) -> Self {
        let mut element = Self::new(node.tag_name().name());
        let mut text = String::new();
        for child in node.children() {
            if child.is_element() {
                element.children.push(Self::from_node(child));
            } else if let Some(t) = child.text().filter(|_| child.is_text()) {
                text.push_str(t);
            }
        }
        if element.children.is_empty() {
            text.trim().clone_into(&mut element.text);
        }
        element
    }

    /// The element as a document, with the XML declaration LabRecorder writes.
    pub fn to_document(&self) -> String {
        let mut out = String::from("<?xml version=\"1.0\"?>\n");
        self.write(&mut out, 0);
        out
    }

    fn write(&self, out: &mut String, depth: usize) {
        let indent = "\t".repeat(depth);
        if self.children.is_empty() {
            if self.text.is_empty() {
                let _ = writeln!(out, "{indent}<{} />", self.name);
            } else {
                let _ = writeln!(out, "{indent}<{0}>{1}</{0}>", self.name, escape(&self.text));
            }
            return;
        }
        let _ = writeln!(out, "{indent}<{}>", self.name);
        for child in &self.children {
            child.write(out, depth + 1);
        }
        let _ = writeln!(out, "{indent}</{}>", self.name);
    }
}

/// Text with the characters XML reserves escaped.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trees_round_trip_through_text_with_reserved_characters() {
        let info = Element::new("info").with("name", "a <b> & 'c'").with_child(
            Element::new("desc").with_child(
                Element::new("channels")
                    .with_child(Element::new("channel").with("label", "AU01_r").with("unit", "")),
            ),
        );
        let text = info.to_document();
        assert!(text.starts_with("<?xml version=\"1.0\"?>\n<info>\n\t<name>a &lt;b&gt;"), "{text}");
        assert_eq!(Element::parse(&text).unwrap(), info);
        assert_eq!(info.text_at("desc/channels/channel/label"), Some("AU01_r"));
        assert_eq!(info.at("desc/nothing"), None);
    }

    #[test]
    fn parsing_keeps_elements_and_trimmed_text_and_reports_bad_xml() {
        let parsed = Element::parse(
            "<?xml version=\"1.0\"?><info>\n <version>1.0</version><!-- c --><x/></info>",
        )
        .unwrap();
        assert_eq!(parsed.text_at("version"), Some("1.0"));
        assert_eq!(parsed.child("x").map(|x| x.text.as_str()), Some(""));
        assert!(Element::parse("<info><a></info>").unwrap_err().contains("1:"));
    }
}
