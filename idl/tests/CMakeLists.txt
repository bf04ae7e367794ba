# idl tests
