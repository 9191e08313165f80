"""Specification-pattern formulas (Dwyer, Avrunin and Corbett, FMSP'98).

The property-specification patterns (absence, existence, universality, precedence,
response, precedence/response chains, each under the scopes globally / before r /
after q / between q and r / after q until r), in the LTL form translators are usually
benchmarked on (the list Spot's `genltl --dac-patterns` prints). Shared by the oracle
tests and `ltlswarm bench ltl`.
"""

from __future__ import annotations

DAC_PATTERNS: tuple[str, ...] = (
    # absence
    "G !p",
    "F r -> (!p U r)",
    "G (q -> G !p)",
    "G ((q & !r & F r) -> (!p U r))",
    "G ((q & !r) -> (!p W r))",
    # existence
    "F p",
    "!r W (p & !r)",
    "G !q | F (q & F p)",
    "G ((q & !r) -> (!r W (p & !r)))",
    "G ((q & !r) -> (!r U (p & !r)))",
    # bounded existence
    "!p W (p W (!p W (p W G !p)))",
    "F r -> ((!p & !r) U (r | ((p & !r) U (r | ((!p & !r) U (r | ((p & !r)"
    " U (r | (!p U r)))))))))",
    "F q -> (!q U (q & (!p W (p W (!p W (p W G !p))))))",
    "G ((q & F r) -> ((!p & !r) U (r | ((p & !r) U (r | ((!p & !r) U (r | ((p & !r)"
    " U (r | (!p U r))))))))))",
    "G (q -> ((!p & !r) U (r | ((p & !r) U (r | ((!p & !r) U (r | ((p & !r)"
    " U (r | (!p W r) | G p)))))))))",
    # universality
    "G p",
    "F r -> (p U r)",
    "G (q -> G p)",
    "G ((q & !r & F r) -> (p U r))",
    "G ((q & !r) -> (p W r))",
    # precedence
    "!p W s",
    "F r -> (!p U (s | r))",
    "G !q | F (q & (!p W s))",
    "G ((q & !r & F r) -> (!p U (s | r)))",
    "G ((q & !r) -> (!p W (s | r)))",
    # response
    "G (p -> F s)",
    "F r -> ((p -> (!r U (s & !r))) U r)",
    "G (q -> G (p -> F s))",
    "G ((q & !r & F r) -> ((p -> (!r U (s & !r))) U r))",
    "G ((q & !r) -> ((p -> (!r U (s & !r))) W r))",
    # precedence chain (s, t precede p)
    "F p -> (!p U (s & !p & X (!p U t)))",
    "F r -> (!p U (r | (s & !p & X (!p U t))))",
    "G !q | (!q U (q & (F p -> (!p U (s & !p & X (!p U t))))))",
    "G ((q & F r) -> (!p U (r | (s & !p & X (!p U t)))))",
    "G (q -> (F p -> (!p U (r | (s & !p & X (!p U t))))))",
    # precedence chain (p precedes s, t)
    "F (s & X F t) -> (!s U p)",
    "F r -> (!(s & !r & X (!r U (t & !r))) U (r | p))",
    "G !q | (!q U (q & (F (s & X F t) -> (!s U p))))",
    "G ((q & F r) -> (!(s & !r & X (!r U (t & !r))) U (r | p)))",
    "G (q -> ((!(s & !r & X (!r U (t & !r))) U (r | p)) | G !(s & X F t)))",
    # response chain (p responds to s, t)
    "G (p -> F (s & X F t))",
    "F r -> ((p -> (!r U (s & !r & X (!r U t)))) U r)",
    "G (q -> G (p -> (s & X F t)))",
    "G ((q & F r) -> ((p -> (!r U (s & !r & X (!r U t)))) U r))",
    "G (q -> ((p -> (!r U (s & !r & X (!r U t)))) W r))",
    # response chain (s, t respond to p)
    "G (s & X F t -> X (F (t & F p)))",
    "F r -> ((s & X (!r U t) -> X (!r U (t & F p))) U r)",
    "G (q -> G (s & X F t -> X (!t U (t & F p))))",
    "G ((q & F r) -> ((s & X (!r U t) -> X (!r U (t & F p))) U r))",
    "G (q -> ((s & X (!r U t) -> X (!r U (t & F p)))"
    " U (r | G (s & X (!r U t) -> X (!r U (t & F p))))))",
    # constrained chain (z must not hold in between)
    "G (p -> F (s & !z & X (!z U t)))",
    "F r -> ((p -> (!r U (s & !r & !z & X ((!r & !z) U t)))) U r)",
    "G (q -> G (p -> (s & !z & X (!z U t))))",
    "G ((q & F r) -> ((p -> (!r U (s & !r & !z & X ((!r & !z) U t)))) U r))",
    "G (q -> ((p -> (!r U (s & !r & !z & X ((!r & !z) U t)))) W r))",
)
