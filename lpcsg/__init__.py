"""lpcsg: grammar-guided GP with learned context-sensitive mutation (LMS via an LPCSG).

General: any BNF grammar (PonyGE2 dialect), any batch fitness function. Genotypes are lxml
derivation trees; the engine is ask/tell with explicit, serialisable state.

>>> g = Grammar.from_file("grammars/snake.bnf")                       # doctest: +SKIP
>>> engine = GPEngine(g, GPConfig(variant="lms"))                     # doctest: +SKIP
>>> state = engine.init(0)                                            # doctest: +SKIP
>>> state, stats = engine.tell(state, fitness_of(engine.ask(state)))  # doctest: +SKIP
"""

from lpcsg import expr
from lpcsg._config import GPConfig
from lpcsg._context import (
    CHOOSERS,
    CONTEXTS,
    AncestorsContext,
    ContextExtractor,
    LearnedChooser,
    PrecedingContext,
    RuleChooser,
    UniformChooser,
    make_chooser,
    make_context,
)
from lpcsg._engine import GenerationStats, GPEngine, GPState
from lpcsg._generate import full, generate, grow, ramped_half_and_half
from lpcsg._grammar import Alternative, Grammar, GrammarError, GrammarWarning, Rule
from lpcsg._lms import LmsEntry, LmsTable
from lpcsg._operators import Limits, crossover, subtree_mutation, tournament
from lpcsg._tree import (
    TreeError,
    clone,
    depth,
    from_xml,
    node_depth,
    phenotype,
    size,
    to_xml,
    validate,
)

__all__ = [
    "CHOOSERS",
    "CONTEXTS",
    "Alternative",
    "AncestorsContext",
    "ContextExtractor",
    "GPConfig",
    "GPEngine",
    "GPState",
    "GenerationStats",
    "Grammar",
    "GrammarError",
    "GrammarWarning",
    "LearnedChooser",
    "Limits",
    "LmsEntry",
    "LmsTable",
    "PrecedingContext",
    "Rule",
    "RuleChooser",
    "TreeError",
    "UniformChooser",
    "clone",
    "crossover",
    "depth",
    "expr",
    "from_xml",
    "full",
    "generate",
    "grow",
    "make_chooser",
    "make_context",
    "node_depth",
    "phenotype",
    "ramped_half_and_half",
    "size",
    "subtree_mutation",
    "to_xml",
    "tournament",
    "validate",
]
