// Named regression cases of the corpus (none yet).
