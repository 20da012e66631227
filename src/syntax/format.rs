//! stub
use super::ast;
use crate::diag::Diagnostic;
use crate::source::SourceId;
pub fn format(_file: &ast::File, _trivia: &ast::Trivia, _text: &str) -> String {
    String::new()
}
pub fn print(_file: &ast::File) -> String {
    String::new()
}
pub fn format_source(_source: SourceId, _text: &str) -> Result<String, Vec<Diagnostic>> {
    Ok(String::new())
}
