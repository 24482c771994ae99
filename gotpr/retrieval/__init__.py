"""Query side: lexical, structured and vector methods, the index."""
