# expect: empty
# nothing here
