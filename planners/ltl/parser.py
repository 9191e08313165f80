"""Parser for LTL formulas in the syntax users write for Spot and ltl2ba.

Operators, loosest binding first: `<->` (also `<=>`), `->` (also `=>`, right
associative), `|` / `||` / `\\/`, `&` / `&&` / `/\\`, the binary temporal operators
`U R W M` (and ltl2ba's `V` for release, right associative), then the unary operators
`! ~ X F G [] <>`. Constants `true false` (also `1 0`). A proposition is an identifier
such as `a`, `b2`, `start_x`. As in Spot, `F G X` letters glued to the front of a
lowercase name are unary operators (`GFa` is `G F a`, so `Fire` reads as `F ire`);
other capitalised names (`Tank`) are propositions.

Errors raise `LtlSyntaxError` with the 1-based `column` and what was `expected` there.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ltlswarm.planners.ltl.syntax import (
    FALSE,
    TRUE,
    And,
    Equiv,
    Finally,
    Formula,
    Globally,
    Implies,
    Next,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    Until,
    WeakUntil,
)


class LtlSyntaxError(ValueError):
    """A formula that cannot be parsed; `column` is 1-based, `expected` says what fits."""

    def __init__(self, text: str, column: int, expected: str, found: str) -> None:
        self.text = text
        self.column = column
        self.expected = expected
        self.found = found
        super().__init__(f"column {column}: expected {expected}, found {found}")


@dataclass(frozen=True, slots=True)
class Token:
    """One lexical token: its kind, its text and its 0-based offset."""

    kind: str  # "prop", "const", "unary", "binary", "(", ")", "end"
    text: str
    offset: int


_SYMBOLS = [
    ("<->", "binary"), ("<=>", "binary"), ("->", "binary"), ("=>", "binary"),
    ("&&", "binary"), ("||", "binary"), ("/\\", "binary"), ("\\/", "binary"),
    ("[]", "unary"), ("<>", "unary"), ("&", "binary"), ("|", "binary"),
    ("!", "unary"), ("~", "unary"), ("(", "("), (")", ")"),
]
_CANONICAL = {
    "<=>": "<->", "=>": "->", "&&": "&", "/\\": "&", "||": "|", "\\/": "|",
    "[]": "G", "<>": "F", "~": "!", "V": "R",
}
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*|[01](?![A-Za-z0-9_])")
_UNARY_WORDS = {"X", "F", "G"}
_BINARY_WORDS = {"U", "R", "W", "M", "V"}
_CONSTANTS = {"true": True, "false": False, "1": True, "0": False}


def tokenize(text: str) -> list[Token]:
    """Split `text` into tokens, ending with an `end` token."""
    tokens: list[Token] = []
    position = 0
    while position < len(text):
        char = text[position]
        if char.isspace():
            position += 1
            continue
        symbol = next((s for s in _SYMBOLS if text.startswith(s[0], position)), None)
        if symbol is not None:
            tokens.append(Token(symbol[1], _CANONICAL.get(symbol[0], symbol[0]), position))
            position += len(symbol[0])
            continue
        match = _WORD.match(text, position)
        if match is None:
            raise LtlSyntaxError(text, position + 1, "a proposition, operator or '('",
                                 repr(char))
        tokens.extend(_word_tokens(match.group(), position))
        position = match.end()
    tokens.append(Token("end", "", len(text)))
    return tokens


def _word_tokens(word: str, offset: int) -> list[Token]:
    if word in _CONSTANTS:
        return [Token("const", word, offset)]
    if word in _BINARY_WORDS:
        return [Token("binary", _CANONICAL.get(word, word), offset)]
    if set(word) <= _UNARY_WORDS:
        return [Token("unary", letter, offset + i) for i, letter in enumerate(word)]
    glued = _GLUED.match(word)
    if glued:  # Spot style: GFa is G F a
        prefix = glued.group(1)
        tokens = [Token("unary", letter, offset + i) for i, letter in enumerate(prefix)]
        return [*tokens, *_word_tokens(word[len(prefix):], offset + len(prefix))]
    return [Token("prop", word, offset)]


_GLUED = re.compile(r"([FGX]+)(?=[a-z_])")


def is_proposition_name(name: str) -> bool:
    """Whether a formula reads `name` as exactly that one proposition.

    False for constants and operator words (`true`, `1`, `G`, `V`, `FG`), for names the
    parser splits into glued unary operators (`Fire` is `F ire`), and for anything that is
    not one identifier (`a b`, `3x`, `h-2`). Tasks and letters are named with this rule, so
    a name they accept is always one a mission formula can mention."""
    if not isinstance(name, str) or _WORD.fullmatch(name) is None:
        return False
    return _word_tokens(name, 0) == [Token("prop", name, 0)]


# binary operator -> (precedence, right associative)
_BINARY = {
    "<->": (1, False), "->": (2, True), "|": (3, False), "&": (4, False),
    "U": (5, True), "R": (5, True), "W": (5, True), "M": (5, True),
}
_BUILD_BINARY = {
    "<->": Equiv, "->": Implies, "|": Or, "&": And,
    "U": Until, "R": Release, "W": WeakUntil, "M": StrongRelease,
}
_BUILD_UNARY = {"!": Not, "X": Next, "F": Finally, "G": Globally}


MAX_NESTING = 200  # deeper formulas are rejected instead of exhausting the stack


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = tokenize(text)
        self.index = 0
        self.depth = 0

    def peek(self) -> Token:
        return self.tokens[self.index]

    def fail(self, expected: str) -> LtlSyntaxError:
        token = self.peek()
        found = "end of input" if token.kind == "end" else repr(token.text)
        return LtlSyntaxError(self.text, token.offset + 1, expected, found)

    def parse(self) -> Formula:
        if self.peek().kind == "end":
            raise self.fail("a formula")
        formula = self.binary(1)
        if self.peek().kind != "end":
            raise self.fail("a binary operator or end of input")
        return formula

    def binary(self, min_precedence: int) -> Formula:
        left = self.unary()
        while True:
            token = self.peek()
            if token.kind != "binary":
                return left
            precedence, right_assoc = _BINARY[token.text]
            if precedence < min_precedence:
                return left
            self.index += 1
            right = self.binary(precedence if right_assoc else precedence + 1)
            left = _BUILD_BINARY[token.text](left, right)

    def unary(self) -> Formula:
        self.depth += 1
        try:
            if self.depth > MAX_NESTING:
                raise self.fail(f"at most {MAX_NESTING} nested operators or parentheses")
            return self._unary()
        finally:
            self.depth -= 1

    def _unary(self) -> Formula:
        token = self.peek()
        if token.kind == "unary":
            self.index += 1
            return _BUILD_UNARY[token.text](self.unary())
        if token.kind == "prop":
            self.index += 1
            return Prop(token.text)
        if token.kind == "const":
            self.index += 1
            return TRUE if _CONSTANTS[token.text] else FALSE
        if token.kind == "(":
            self.index += 1
            if self.peek().kind == ")":
                raise self.fail("a formula inside '( )'")
            inner = self.binary(1)
            if self.peek().kind != ")":
                raise self.fail("')' or a binary operator")
            self.index += 1
            return inner
        raise self.fail("a proposition, 'true', 'false', a unary operator or '('")


def parse(text: str) -> Formula:
    """Parse `text` into a `Formula`; raise `LtlSyntaxError` naming column and expectation."""
    if not isinstance(text, str):
        raise TypeError(f"parse() needs a str, got {type(text).__name__}")
    formula = _Parser(text).parse()
    if _depth(formula) > MAX_DEPTH:
        raise LtlSyntaxError(text, 1, f"a formula at most {MAX_DEPTH} operators deep",
                             "a deeper formula")
    return formula


MAX_DEPTH = 300  # the rewriting and translation recurse over the syntax tree


def _depth(formula: Formula) -> int:
    deepest = 0
    stack = [(formula, 1)]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        stack.extend((child, depth + 1) for child in node.children())
    return deepest
