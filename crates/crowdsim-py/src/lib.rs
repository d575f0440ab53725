// bindings: see issue 3
