"""Stage 4, code generation: CasADi graphs of the law, the C printer, templates, the generated directory."""
