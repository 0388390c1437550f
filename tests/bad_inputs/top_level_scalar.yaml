# expect: mapping
42
