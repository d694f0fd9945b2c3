color f()
{
    return f() * 0.5;
}
