//! The doc comments of bus-types' sources, read with `syn`: what each payload field, code,
//! constant and name means, in the words of the source.
//!
//! Why from the source and not written beside the field list of `bus_types::layout`: one place
//! for each fact. A field's unit and meaning are written once, in its doc comment in
//! the module of its direction (plant_to_agent.rs, ...), where rustdoc shows them and where whoever changes the field sees them; the
//! layout listing holds only names, which the compiler checks against the structs. `syn` is a
//! dev-dependency, so the binaries do not carry any of this.

use std::collections::BTreeMap;
use std::path::Path;

/// A documented item with documented members (fields of a struct, variants of an enum).
#[derive(Debug, Default)]
pub struct Item {
    /// The item's doc, one line.
    pub doc: String,
    /// `(member, doc, discriminant)` in source order.
    pub members: Vec<(String, String, Option<u64>)>,
}

/// Every doc comment that the generated files quote.
#[derive(Debug, Default)]
pub struct Docs {
    /// Structs and enums by name.
    pub types: BTreeMap<String, Item>,
    /// Top-level constants and functions by name.
    pub items: BTreeMap<String, String>,
    /// Methods of `ServiceNames` by name.
    pub names: BTreeMap<String, String>,
}

impl Docs {
    /// Reads `lib.rs`, the bus payloads' modules (one per direction), `codes.rs`, `names.rs`
    /// and `services.rs` of `src`.
    pub fn read(src: &Path) -> Self {
        let mut docs = Docs::default();
        for file in [
            "lib.rs",
            "plant_to_agent.rs",
            "agent_to_agent.rs",
            "agent_to_plant.rs",
            "orchestrator_to_plant.rs",
            "plant_to_orchestrator.rs",
            "tool_to_orchestrator.rs",
            "orchestrator_to_tool.rs",
            "orchestrator_to_agent.rs",
            "codes.rs",
            "names.rs",
            "services.rs",
        ] {
            let path = src.join(file);
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
            let ast = syn::parse_file(&text)
                .unwrap_or_else(|e| panic!("cannot parse {}: {e}", path.display()));
            for item in &ast.items {
                docs.add(item);
            }
        }
        docs
    }

    fn add(&mut self, item: &syn::Item) {
        match item {
            syn::Item::Struct(s) => {
                let members = s
                    .fields
                    .iter()
                    .map(|f| {
                        let name = f.ident.as_ref().expect("named fields").to_string();
                        (name, doc_of(&f.attrs), None)
                    })
                    .collect();
                self.types.insert(
                    s.ident.to_string(),
                    Item {
                        doc: doc_of(&s.attrs),
                        members,
                    },
                );
            }
            syn::Item::Enum(e) => {
                let members = e
                    .variants
                    .iter()
                    .map(|v| {
                        let value = v.discriminant.as_ref().and_then(|(_, expr)| match expr {
                            syn::Expr::Lit(syn::ExprLit {
                                lit: syn::Lit::Int(i),
                                ..
                            }) => i.base10_parse::<u64>().ok(),
                            _ => None,
                        });
                        (v.ident.to_string(), doc_of(&v.attrs), value)
                    })
                    .collect();
                self.types.insert(
                    e.ident.to_string(),
                    Item {
                        doc: doc_of(&e.attrs),
                        members,
                    },
                );
            }
            syn::Item::Const(c) => {
                self.items.insert(c.ident.to_string(), doc_of(&c.attrs));
            }
            syn::Item::Fn(f) => {
                self.items.insert(f.sig.ident.to_string(), doc_of(&f.attrs));
            }
            syn::Item::Impl(i) => {
                let is_names = matches!(&*i.self_ty, syn::Type::Path(p)
                    if p.path.is_ident("ServiceNames"));
                if is_names && i.trait_.is_none() {
                    for m in &i.items {
                        if let syn::ImplItem::Fn(f) = m {
                            self.names.insert(f.sig.ident.to_string(), doc_of(&f.attrs));
                        }
                    }
                }
            }
            _ => {}
        }
    }

    /// The doc of type `name`.
    pub fn of_type(&self, name: &str) -> &Item {
        self.types
            .get(name)
            .unwrap_or_else(|| panic!("no documented struct or enum `{name}` in bus-types/src"))
    }

    /// The doc of member `member` of type `ty`.
    pub fn of_member(&self, ty: &str, member: &str) -> &str {
        self.of_type(ty)
            .members
            .iter()
            .find(|(m, _, _)| m == member)
            .map(|(_, d, _)| d.as_str())
            .unwrap_or_else(|| panic!("`{ty}` has no member `{member}` in bus-types/src"))
    }

    /// The doc of top-level constant or function `name`.
    pub fn of_item(&self, name: &str) -> &str {
        self.items
            .get(name)
            .unwrap_or_else(|| panic!("no top-level item `{name}` in bus-types/src"))
    }

    /// The doc of `ServiceNames::method`.
    pub fn of_name(&self, method: &str) -> &str {
        self.names
            .get(method)
            .unwrap_or_else(|| panic!("no method `ServiceNames::{method}` in bus-types/src"))
    }
}

/// The `///` lines of `attrs` as one line of Markdown, rustdoc links reduced to their code.
fn doc_of(attrs: &[syn::Attribute]) -> String {
    let lines: Vec<String> = attrs
        .iter()
        .filter(|a| a.path().is_ident("doc"))
        .filter_map(|a| match &a.meta {
            syn::Meta::NameValue(nv) => match &nv.value {
                syn::Expr::Lit(syn::ExprLit {
                    lit: syn::Lit::Str(s),
                    ..
                }) => Some(s.value()),
                _ => None,
            },
            _ => None,
        })
        .map(|l| l.strip_prefix(' ').unwrap_or(&l).trim_end().to_string())
        .collect();
    // Stop at the first code block (doctests), join the rest into one line.
    let prose: Vec<&str> = lines
        .iter()
        .map(String::as_str)
        .take_while(|l| !l.starts_with("```"))
        .filter(|l| !l.is_empty())
        .collect();
    unlink(&prose.join(" "))
}

/// Rustdoc links to plain code: ``[`crate::X`]`` and ``[`X`](path)`` become `` `X` ``. Code
/// spans are copied untouched (`[v_c; w_c]` in one is no link).
pub fn unlink(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(c) = rest.chars().next() {
        if c == '`' {
            let end = rest[1..].find('`').map_or(rest.len(), |i| i + 2);
            out.push_str(&rest[..end]);
            rest = &rest[end..];
            continue;
        }
        if c == '[' {
            if let Some(close) = rest.find(']') {
                let inner = &rest[1..close];
                if inner.len() >= 2 && inner.starts_with('`') && inner.ends_with('`') {
                    let mut after = &rest[close + 1..];
                    if after.starts_with('(') {
                        if let Some(p) = after.find(')') {
                            after = &after[p + 1..];
                        }
                    }
                    out.push('`');
                    out.push_str(short_path(&inner[1..inner.len() - 1]));
                    out.push('`');
                    rest = after;
                    continue;
                }
            }
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    out
}

/// `crate::codes::Phase::TimedOut` -> `Phase::TimedOut`: leading module segments dropped.
fn short_path(path: &str) -> &str {
    let mut p = path;
    while let Some((head, tail)) = p.split_once("::") {
        if head.chars().all(|c| c.is_ascii_lowercase() || c == '_') {
            p = tail;
        } else {
            break;
        }
    }
    p
}

#[test]
fn links_become_code_and_code_spans_stay() {
    assert_eq!(
        unlink("One of [`crate::codes::Phase`], see [`Reply`](crate::Reply) and `[a; b]`."),
        "One of `Phase`, see `Reply` and `[a; b]`."
    );
    assert_eq!(unlink("[`Phase::TimedOut`]"), "`Phase::TimedOut`");
    assert_eq!(unlink("a [plain] bracket"), "a [plain] bracket");
}
