"""What a person looks at: figures, animations, run reports and the browser tool (``gui``).

Rule: may import every layer below (``common`` .. ``jobs``, ``engines``); nothing below imports
a view, so the library runs without matplotlib being loaded.
"""
