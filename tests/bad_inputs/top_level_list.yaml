# expect: mapping
- a
- b
